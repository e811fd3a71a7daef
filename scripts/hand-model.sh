#!/usr/bin/env bash
# A shipped hand's model, end to end: generate its data, train, measure (Table I, the label
# ceiling, the planning study) and export the weights with their card.
#
#   scripts/hand-model.sh HAND WORK [generate options...]
#
# HAND is a shipped hand's name (`grasp6d hands`), WORK a folder outside the repo for the data and
# the run. Options after WORK go to `grasp6d generate` after the defaults below (later ones win:
# e.g. `--objects procedural:120:21 --scale 0.35 --camera fov=0.288` for the 2F-85; the planning
# study takes the same --scale). Every stage
# resumes when run again (generation and training resume; a finished measurement is kept), so a
# killed run is restarted with the same command. Results: docs/results/hands_HAND_*.json and
# fixtures/model_HAND/ (WORK/notes.md, when there, is appended
# to the card). Two cores take about an hour for the default 120 objects.
set -euo pipefail
# (all in a function, read whole before it runs: editing the file cannot change a running job)
main() {
  [ $# -ge 2 ] || { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
  hand=$1 work=$2
  shift 2
  repo=$(cd "$(dirname "$0")/.." && pwd)
  results=$repo/docs/results
  data=$work/data run=$work/run
  mkdir -p "$work"

  grasp6d generate --objects procedural:120:31 --grasps-per-object 500 --images-per-object 100 \
    --seed 31 --shakes 10 --compression lzf --sampling spacing=0.02 \
    --hand "$hand" --out "$data" --no-progress "$@"
  grasp6d train --data "$data" --out "$run" --epochs 22 --batch 256 --grasps-per-image 16 \
    --dropout 0.2 --encoding 6d --no-progress

  measure() { # measure NAME COMMAND...: COMMAND --json WORK/NAME.json, unless a finished one is there
    local name=$1
    shift
    [ -s "$work/$name.json" ] || "$@" --json "$work/$name.json" --no-progress
    cp "$work/$name.json" "$results/hands_${hand}_$name.json"
  }
  measure classifier grasp6d evaluate classifier --model "$run" --data "$data" --grasps-per-image 200
  measure ceiling grasp6d evaluate ceiling --data "$data" --grasps 300 --repeats 8
  scale=() # the planning study's objects at the data's --scale
  for ((i = 1; i < $#; i++)); do [ "${!i}" = --scale ] && j=$((i + 1)) && scale=(--scale "${!j}"); done
  measure planner grasp6d evaluate planner --model "$run" --objects procedural:20:777 \
    --problems 100 --verify 8 "${scale[@]}"

  notes=()
  [ -s "$work/notes.md" ] && notes=(--notes "$work/notes.md")
  grasp6d export "$run" --data "$data" --evaluation "$work/classifier.json" \
    --out "$repo/fixtures/model_$hand" "${notes[@]}"
  echo "done: $repo/fixtures/model_$hand, $results/hands_${hand}_{classifier,ceiling,planner}.json"
}

main "$@"
