"""``python -m aamverify`` runs the command line."""

import sys

from aamverify.cli import main

sys.exit(main())
