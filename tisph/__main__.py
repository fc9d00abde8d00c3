import sys

from tisph.app.cli import main

sys.exit(main())
