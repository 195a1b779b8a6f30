"""Layer 1, the paper's world: the arm's Denavit–Hartenberg model (:mod:`.kinematics`), the reaching
task as a gymnasium environment (:mod:`.env`), the four agents on one TD3 core (:mod:`.agents`), and
the paper's evaluation indexes (:mod:`.metrics`). Imports only :mod:`replication.common`."""
