"""At each Eq. (5) wander collision under line noise: was the last psi_r the noise-free one?"""
# usage: python flips.py SOURCE_POLICY.npz READING RHO
import json
import sys

import numpy as np

from rlpr.kernels import rlpr_code
from rlpr.policy import load_policy
from rlpr.readings import get_reading
from rlpr.regions import num_bits
from rlpr.transfer import vote_transfer
from sim.config import COLLISION, RUNNING
from sim.loading import load_world
from sim.placement import sense_at
from sim.simulator import Simulator

policy_path, reading_name, rho = sys.argv[1], sys.argv[2], int(sys.argv[3])
reading = get_reading(reading_name)
policy = load_policy(policy_path)
_, codes, _ = policy.rows()
split = policy.variant == "split"
pi = vote_transfer(codes, policy.effective_q(), 1 << num_bits("split" if split else "eq1"))
def code(s):
    return int(rlpr_code(s.buffers.lines, s.num_lines, split, s.config.robot_radius,
                         reading.near_depth))
out = {}
for world in ("loop", "wing", "annex"):
    w = load_world(world)
    noisy = Simulator(w, reading.sim(rho=rho), seed=1)
    clean = Simulator(w, reading.sim(rho=None), seed=2)
    collisions = flipped = steps = flips_all = 0
    for _run in range(32):
        noisy.reset()
        history = []
        for _t in range(1000):
            c = code(noisy)
            sense_at(clean, tuple(noisy.pose))
            history.append(c != code(clean))
            a = int(np.argmax(pi.q[c]))
            r = noisy.step(a)
            steps += 1
            if noisy.status == COLLISION:
                collisions += 1
                flipped += any(history[-5:])
                break
            if noisy.status != RUNNING:
                noisy.reset()
        flips_all += sum(history)
    out[world] = {"runs": 32, "collisions": collisions, "last_5_obs_flipped": flipped,
                  "share_of_all_obs_flipped": round(flips_all / steps, 3)}
print(json.dumps(out))
