"""``python -m baxter_redundancy``: the same as the ``baxter-redundancy`` command."""

from baxter_redundancy.cli import main

if __name__ == "__main__":
    main()
