import sys

from faultgen.cli import main

sys.exit(main())
