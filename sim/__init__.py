"""RLPR Lab simulator: worlds, robot, sensors, noise, Gymnasium env. Knows nothing of learning."""
