# A validation set for the cpu-study F^Tz runs: the cpu-study settings with another seed, so
# its 300 samples are fresh draws of the same distribution (cpu-study itself has no val split:
# its test split stays untouched while settings such as test-time averaging are chosen here).
#   bedlamcc generate --config cpu-study-val --out data/cpu-study-val --workers 2
name: bedlamcc-cpu-study-val
seed: 3
num_samples: 300
shard_size: 100
splits: {train: 0.0, val: 1.0, test: 0.0}
render:
  resolution: [128, 128]
  samples: 8
  denoise: false
  device: cpu
body:
  model: anny
