import sys

from nnfb.cli import main

sys.exit(main())
