"""Command-line tools of the VAA stack: the ``vaa`` command."""
