import sys

from stewart_apc.cli import main

sys.exit(main())
