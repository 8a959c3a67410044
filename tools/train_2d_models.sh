#!/usr/bin/env bash
# Every model of the 2D-joint route to F^pose, from scratch on CPU, resumable (run it again after
# an interruption: each command continues its run folder). Two lanes train at once, one thread
# each (the models of one lane do not wait for the other's):
#   renders: the heatmap network on DATA's renders (DATA: a dataset folder, or several joined by
#            commas, e.g. data/cpu-study,data/cpu-study-extra), then Tz from the joints' layout,
#            trained beside DATA's renders with that network's own 2D joints (data.detected, cut
#            as portraits are 30 % of the time);
#   draws:   the lifter's base, then its Tz-conditioned control stage;
# the drawn-body models (Tz from the joints, the lifter) train on bodies and cameras drawn from
# DATASET's samplers (no rendering) and share one pool of bodies, RUNS/body_pool-DATASET.npz.
# The draws lane writes its progress to RUNS/train-draws.log.
# Usage: tools/train_2d_models.sh DATA RUNS [DATASET]    e.g. data/cpu-study runs cpu-study
set -euo pipefail
data=${1:?usage: tools/train_2d_models.sh DATA RUNS [DATASET]}
runs=${2:?usage: tools/train_2d_models.sh DATA RUNS [DATASET]}
dataset=${3:-cpu-study}
IFS=, read -ra data_dirs <<<"$data"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
pool="$runs/body_pool-$(basename "$dataset" .yaml).npz"
draws_log="$runs/train-draws.log"

# the detected renders get only the portrait cut on top of the network's own errors
detected_noise="jitter: 0, drop: 0, limb_drop: 0, outlier: 0, frame: 0.3"

renders_lane() {
    blade train-keypoints --config keypoints-cpu --data "${data_dirs[@]}" --out "$runs/keypoints"
    local keypoints folders
    keypoints=$(ls "$runs/keypoints/checkpoints/"step_*.pt | tail -1)
    folders=$(IFS=,; echo "${data_dirs[*]}")
    blade train-tz-joints --config tzjoints-cpu --set "data.dataset=$dataset" --set "data.pool_file=$pool" \
        --set "data.detected={data: [$folders], keypoints: $keypoints, repeat: 8, noise: {$detected_noise}}" \
        --out "$runs/tzjoints"
}

draws_lane() {
    blade train-lifter --config lifter-cpu --set "data.dataset=$dataset" --set "data.pool_file=$pool" \
        --out "$runs/lifter-base"
    local base
    base=$(ls "$runs/lifter-base/checkpoints/"step_*.pt | tail -1)
    blade train-lifter --config lifter-cpu --set "data.dataset=$dataset" --set "data.pool_file=$pool" \
        --out "$runs/lifter" --set stage=control --set "base_checkpoint=$base"
}

mkdir -p "$runs"
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
echo "training the lifter (base, then control) alongside; its progress: $draws_log"
draws_lane >"$draws_log" 2>&1 &
draws=$!
renders_lane
echo "heatmap network and joints' Tz done after $((SECONDS / 60)) min; waiting for the lifter"
if ! wait "$draws"; then
    echo "tools/train_2d_models.sh: the lifter lane failed; its log: $draws_log" >&2
    exit 1
fi
trap - EXIT
echo "all models trained in $((SECONDS / 60)) min: $runs/{keypoints,tzjoints,lifter-base,lifter}"
