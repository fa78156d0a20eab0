#!/usr/bin/env bash
# The main job from a fresh machine. Until the simulator lands this is the
# data path end to end: set up, then load and summarise every scenario file
# given (default: the WOMD and GPUDrive fixtures in ../shared/data).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh

files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  shopt -s nullglob
  files=(../shared/data/womd/*.tfrecord* ../shared/data/gpudrive/*.json)
fi
if [ ${#files[@]} -eq 0 ]; then
  echo "run.sh: no scenario files given and none found in ../shared/data;" >&2
  echo "        pass WOMD .tfrecord or GPUDrive .json paths: bash scripts/run.sh FILE..." >&2
  exit 2
fi
for f in "${files[@]}"; do
  .venv/bin/mdgsim inspect "$f"
done
