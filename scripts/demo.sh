#!/usr/bin/env bash
# The main job on the embedded default: simulate the paper's baseline cluster, fit it, report.
source "$(dirname "$0")/env.sh"
exec bayeswl demo --out "${1:-out/demo}"
