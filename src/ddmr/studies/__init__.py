"""Studies: many runs arranged to answer a question (``reproduce``: the thesis's chapter 5,
``compare``: controllers on identical conditions, ``sweep``: Monte-Carlo and grid sweeps)."""
