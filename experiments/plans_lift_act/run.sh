#!/usr/bin/env bash
# The ACT plans experiment's three seeds: the BC experiment's script with this folder's configs.
set -euo pipefail
exec "$(dirname "$0")/../plans_lift_bc/run.sh" "${1:-runs/plans_lift_act}" plans_lift_act
