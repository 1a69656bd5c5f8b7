#!/usr/bin/env bash
# The three seeds one after another in one run folder (so each reuses π0's and the others' jobs by key);
# each seed's results are kept beside it as results_seed<S>.json. Resumable: run it again after a stop.
#   experiments/plans_lift_bc/run.sh [RUN_DIR] [EXPERIMENT]   (EXPERIMENT: plans_lift_bc, or plans_lift_act)
set -euo pipefail
cd "$(dirname "$0")/../.."
experiment="${2:-plans_lift_bc}"
out="${1:-runs/$experiment}"
for seed in 0 1 2; do
  .venv/bin/vantage run "experiments/$experiment/seed${seed}.yaml" --out "$out" --resume
  cp "$out/results.json" "$out/results_seed${seed}.json"
done
