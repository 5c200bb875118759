"""Share of observations whose psi_r has no data in the Eq. (5) transfer, per world and noise."""
# usage: python unseen.py SOURCE_POLICY.npz READING
import json
import sys
from pathlib import Path

from repro.report.measured import _unseen
from rlpr.readings import get_reading

policy, reading = Path(sys.argv[1]), sys.argv[2]
print(json.dumps(_unseen(policy, get_reading(reading)), indent=1))
