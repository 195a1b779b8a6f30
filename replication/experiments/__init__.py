"""Layer 2, running experiments: what to train (:mod:`.profiles` and their typed overrides,
:mod:`.seeds`, :mod:`.readings`: the readings, the pilot and the held-out comparison,
:mod:`.constants`), the run store (:mod:`.runs`, :mod:`.store`), the batched trainer and the grid
(:mod:`.training`, :mod:`.batch`, :mod:`.grid`, :mod:`.ray_executor`), the kernel modes
(:mod:`.kernels`) and ``replicate verify`` (:mod:`.verify`), evaluation episodes, the SB3 peer, the
equal-budget tuning and the diagnosis of ATRTD3's collapse. Imports the domain."""
