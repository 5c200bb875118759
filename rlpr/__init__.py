"""RLPR representation, learners, transfer and the paper's experiments. Knows nothing of the web."""
