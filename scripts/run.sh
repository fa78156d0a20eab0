#!/usr/bin/env bash
# The main job from a fresh machine: set up, then benchmark every planner
# (log replay, constant velocity, IDM, the shipped MDG model) for the SDC
# against log (non-reactive), IDM and MDG (reactive) traffic on held-out
# built-in scenarios, scored by nuPlan's closed-loop rules, with the plots
# in bench/, and the backgrounds as Sim Agents (WOSAC 2025) on the first 3; then score the shipped MDG checkpoint open loop, and summarise
# any scenario files given (default: the WOMD and GPUDrive fixtures in
# ../shared/data, when present).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

.venv/bin/mdgsim bench --scenes "${SCENES:-30}" --wosac "${WOSAC_SCENES:-3}" --out "${BENCH_OUT:-bench}" --quiet

# The shipped MDG checkpoint, open loop on held-out built-in scenes.
echo
.venv/bin/mdgsim eval-openloop pretrained --scenes "${MDG_SCENES:-12}" --samples 4 --schedules one_step,time:5 --quiet

files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  shopt -s nullglob
  files=(../shared/data/womd/*.tfrecord* ../shared/data/gpudrive/*.json)
fi
for f in "${files[@]}"; do
  echo
  .venv/bin/mdgsim inspect "$f"
done
