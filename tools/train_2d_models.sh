#!/usr/bin/env bash
# Every model of the 2D-joint route to F^pose, from scratch on CPU, resumable (run it again after
# an interruption: each command continues its run folder):
#   the heatmap network on DATA's renders; Tz from the joints' layout, the lifter's base and its
#   Tz-conditioned control stage on bodies and cameras drawn from DATASET's samplers (no rendering).
# Usage: tools/train_2d_models.sh DATA RUNS [DATASET]    e.g. data/cpu-study runs cpu-study
set -euo pipefail
data=${1:?usage: tools/train_2d_models.sh DATA RUNS [DATASET]}
runs=${2:?usage: tools/train_2d_models.sh DATA RUNS [DATASET]}
dataset=${3:-cpu-study}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
blade train-keypoints --config keypoints-cpu --data "$data" --out "$runs/keypoints"
blade train-tz-joints --config tzjoints-cpu --set "data.dataset=$dataset" --out "$runs/tzjoints"
blade train-lifter --config lifter-cpu --set "data.dataset=$dataset" --out "$runs/lifter-base"
base=$(ls "$runs/lifter-base/checkpoints/"step_*.pt | tail -1)
blade train-lifter --config lifter-cpu --set "data.dataset=$dataset" --out "$runs/lifter" \
    --set stage=control --set "base_checkpoint=$base"
