"""Layer 3, from committed logs to evidence: the paper's artefacts (:mod:`.paper`), statistics
(:mod:`.stats`), the readings study (:mod:`.evidence`), the pilot and held-out comparison
(:mod:`.pilot`). Imports no torch (tested): it reads files the experiments wrote."""
