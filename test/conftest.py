import sys
from pathlib import Path

# test helpers (rostest_util) import as top-level modules
sys.path.insert(0, str(Path(__file__).resolve().parent))
