import sys

from ridax.cli import main

sys.exit(main())
