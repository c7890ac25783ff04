#!/usr/bin/env bash
# Trains the 14 shipped checkpoints (7 learned methods x push/pull) with the `demo` profile on the
# small datasets in data/ (60 anchors each, with their pairs). Two trainings at a time, one thread
# each. Usage: bash checkpoints/train_demo.sh   (from the repository root)
set -euo pipefail
PY=${PY:-.venv/bin/python}
jobs=()
for task in push pull; do
  jobs+=("w2a $task data/train_${task}_gripper")
  jobs+=("w2a_r $task data/train_${task}")
  jobs+=("o2o $task data/train_${task}")
  jobs+=("o2o_m $task data/train_multi_${task}")
  jobs+=("ours_no_of $task data/train_${task}")
  jobs+=("ours_no_cl $task data/train_${task}")
  jobs+=("ours $task data/train_${task}")
done
printf '%s\n' "${jobs[@]}" | OMP_NUM_THREADS=1 xargs -P 2 -L 1 bash -c \
  "$PY -m harness train \$0 --task \$1 --data \$2 --out checkpoints/\$0_\$1.pt --profile demo --quiet \
   > checkpoints/\$0_\$1.log 2>&1 && echo done \$0 \$1"
# Ship weights only, in float16 (methods.checkpoints.export_weights): ~5x smaller files.
for f in checkpoints/*.pt; do
  $PY -c "import sys; from methods.checkpoints import export_weights; export_weights(sys.argv[1])" "$f"
done
