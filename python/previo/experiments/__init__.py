"""Reproductions of the seed papers' results, one module per result.

Each module defines `add_arguments(parser)` and `run(args) -> int`; `previo reproduce NAME` runs it.
It prints a table and writes its plots (PNG) under --out.
"""

# name -> module (imported only when run)
EXPERIMENTS = {
    "forster-fig10": "previo.experiments.forster_fig10",
    "liu-table1": "previo.experiments.liu_table1",
    "liu-fig5": "previo.experiments.liu_fig5",
    "martinelli-init": "previo.experiments.martinelli_init",
    "martinelli-ekf": "previo.experiments.martinelli_ekf",
    "martinelli-table1": "previo.experiments.martinelli_table1",
}
