"""``python -m ddmr``: the command line (``ddmr.cli``)."""

from ddmr.cli import main

main()
