# Egocentric: a 190-degree fisheye worn on the head, looking down at its wearer (the view of
# xR-EgoPose, Mo2Cap2 and UnrealEgo, with exact labels). Every key and its units:
# bedlamcc/config/dataset.py; bedlamcc config egocentric prints them all.
name: bedlamcc-egocentric
seed: 0
num_samples: 100000
shard_size: 500
splits: {train: 0.9, val: 0.05, test: 0.05}
camera:
  mount: head                     # placed from the posed joints (bedlamcc/mounts.py)
  head_mount: {forward_m: 0.15, up_m: 0.08}   # a cap's brim: ahead of and above the head joint
  min_clearance: 0.02             # moves forward in 2 cm steps until the skin is this far
  lens:
    model: fisheye_equisolid      # r = 2 f sin(theta / 2): most real fisheyes
    fov_deg: 190.0
    f_mm: 12.0                    # the 190-degree circle fills the 36 mm sensor's width
lighting:
  hdri_strength: [0.6, 1.4]
  hdri_rotation_deg: [0.0, 360.0]
render:
  resolution: [256, 256]
  samples: 16
  denoise: true
  denoise_prefilter: fast
  world_map_resolution: 1024
  device: auto
body:
  model: anny
