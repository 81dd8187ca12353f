"""``python -m baxter_redundancy.cli``: the same as the ``baxter-redundancy`` command."""

from baxter_redundancy.cli import main

main()
