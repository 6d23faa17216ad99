import sys

from grasp_cell.cli import main

sys.exit(main())
