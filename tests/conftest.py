import sys
from pathlib import Path

# The reference computations in brute.py are a helper module, not a test.
sys.path.insert(0, str(Path(__file__).parent))
