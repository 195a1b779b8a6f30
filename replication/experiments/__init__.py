"""Layer 2, running experiments: what to train (:mod:`.design`: profiles, groups, readings, pilot,
held-out comparison, seed blocks), the run store (:mod:`.runs`), the batched trainer and the grid
(:mod:`.training`, :mod:`.runner`, :mod:`.ray_executor`), evaluation episodes, the SB3 peer and the
equal-budget tuning. Imports the domain."""
