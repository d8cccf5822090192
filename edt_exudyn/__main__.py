from edt_exudyn.apps.cli import main
import sys
sys.exit(main())
