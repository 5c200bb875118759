"""RLPR Lab simulator: worlds, robot, sensors, noise and a Gymnasium env. Knows nothing of learning."""
