"""``python -m ctxnav``: the same command line as the ``ctxnav`` script."""

from ctxnav.cli import main

main()
