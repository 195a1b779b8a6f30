"""Layer 4, what a reader sees: figures, words computed from numbers, tables, the notebooks and their
execution, the README's generated blocks, the report and the animation."""
