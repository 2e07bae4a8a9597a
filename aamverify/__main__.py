"""``python -m aamverify`` runs the command line."""

from aamverify.cli import run

run()
