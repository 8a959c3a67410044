# Tiny dataset for `make demo` and the tests: paper sampling, small images, few samples.
name: bedlamcc-quickstart
seed: 0
num_samples: 48
shard_size: 16
splits: {train: 0.75, val: 0.0, test: 0.25}
render:
  resolution: [128, 128]
  samples: 8
  denoise: false
  device: cpu
body:
  model: anny
