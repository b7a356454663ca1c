import sys

from synergy_cli import main

sys.exit(main())
