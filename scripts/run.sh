#!/usr/bin/env bash
# The main job from a fresh machine: set up, then compare reactive (IDM)
# against non-reactive (log replay) traffic on the built-in scenarios, score
# the shipped MDG checkpoint open loop against constant velocity and IDM, and
# summarise any scenario files given (default: the WOMD and GPUDrive
# fixtures in ../shared/data, when present).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

cargo run --release -q -p mdgsim-env --example reactive_vs_log -- --seeds "${SEEDS:-20}"

# The shipped MDG checkpoint, open loop on held-out built-in scenes.
echo
.venv/bin/mdgsim eval-openloop pretrained --scenes "${MDG_SCENES:-12}" --samples 4 --schedules one_step,time:5 --quiet

# MDG in the loop: every vehicle driven by MDG at 1 Hz (with and without
# reuse), against IDM (reactive) and the log (non-reactive).
echo
.venv/bin/mdgsim eval-closedloop pretrained --scenes "${MDG_SCENES:-12}" --quiet

files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  shopt -s nullglob
  files=(../shared/data/womd/*.tfrecord* ../shared/data/gpudrive/*.json)
fi
for f in "${files[@]}"; do
  echo
  .venv/bin/mdgsim inspect "$f"
done
