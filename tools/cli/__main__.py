"""`python -m tools.cli`: the epg command line."""
import sys

from tools.cli import main

sys.exit(main())
