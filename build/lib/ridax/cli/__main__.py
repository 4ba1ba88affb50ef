import sys

from ridax.cli.app import main

sys.exit(main())
