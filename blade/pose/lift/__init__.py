"""F^pose as a lifter: 2D joints + visibility (+ Tz) -> body shape and pose (:mod:`.net`),
trained on bodies and cameras drawn from the generator's own samplers (:mod:`.draws`)."""
