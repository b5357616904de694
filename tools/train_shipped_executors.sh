#!/usr/bin/env bash
# Long, resumable training of the executors that are to ship as wsnerf's defaults (issue 26):
# reads configs/executors/shipped.json, generates its data once, then runs `wsnerf train-deblur`
# on it at one thread and low priority, so that it can run for days beside other work. Kill it
# at any time; running it again resumes from the last checkpoint (train-deblur is resumable and
# a finished run is a no-op).
#   nohup bash tools/train_shipped_executors.sh [WORK_DIR] > shipped.log 2>&1 &
set -euo pipefail
src="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-${src}/../executor_training}"
exe="${WSNERF_EXE:-${src}/build/wsnerf}"
config="${src}/configs/executors/shipped.json"
mkdir -p "${work}"
# The binary may be rebuilt while this runs for days: train with a copy of it.
cp "${exe}" "${work}/wsnerf"
read_json() { python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "${config}" "$1"; }
data="${work}/data"
if [ ! -f "${data}/generator.json" ]; then
  nice -n 19 "${work}/wsnerf" generate --preset "$(read_json "j['data']['preset']")" \
    --split "$(read_json "j['data']['split']")" --seed "$(read_json "j['data']['seed']")" \
    --test-scenes 0 --train-scenes "$(read_json "j['data']['train_scenes']")" \
    --threads 1 --quiet --out "${data}"
fi
sets=()
while IFS= read -r s; do sets+=(--set "$s"); done < <(read_json "'\n'.join(j['train_deblur']['set'])")
exec nice -n 19 "${work}/wsnerf" train-deblur --data "${data}" --out "${work}/run" \
  --preset "$(read_json "j['train_deblur']['preset']")" --seed "$(read_json "j['train_deblur']['seed']")" \
  --threads 1 "${sets[@]}"
