"""Real survey data: sky catalogues and their projection (``sky``), cluster files with X-ray
positions as priors (``clusters``), fitting a sample and stacking its gas − dark-matter offsets
(``fit_clusters``), and a simulated sample on the sky with a known offset (``bullet_sample``)."""
