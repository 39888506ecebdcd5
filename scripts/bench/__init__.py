"""`make bench` (``python -m scripts.bench``): one module per tool, each with ``run() ->
{metric: number}`` that prints its own table and runs its memory and Blender parts in fresh
processes; ``__main__`` runs every module in an interpreter of its own and reports."""
