"""Analysis of result files: offsets, bias statistics, evidence comparison, forecasts."""
