# Far-range counterpart of cpu-study, for the F^pose base stage (AiOS, the base BLADE starts
# from, was trained on far-range data): the cpu-study settings with every camera 1.2-10 m from
# the pelvis (1/d uniform in [1/10, 1/1.2]).
#   bedlamcc generate --config far-study --out data/far-study --workers 2
name: bedlamcc-far-study
seed: 2
num_samples: 2200
shard_size: 100
splits: {train: 0.909, val: 0.0, test: 0.091}
camera:
  distance:
    kind: inverse_mixture
    near_fraction: 0.0
    far: [1.2, 10.0]
render:
  resolution: [128, 128]
  samples: 8
  denoise: false
  device: cpu
body:
  model: anny
