"""The paper's figures (Zhou & Hauser 2017), defined once for every comparison beside them."""

from __future__ import annotations

#: Table I, correct predictions on seen objects (%), by part, and on unseen objects (IV.A).
TABLE_I = {
    "train": 88.9,  # image train / grasp train
    "image_train/grasp_test": 88.7,
    "image_test/grasp_train": 88.1,
    "image_test/grasp_test": 88.1,
    "unseen": 83.3,
}
#: The planning study (IV.B): robust after one and after ten shakes, BFGS from perturbed starts,
#: and uniform random poses.
PLANNING = {"bfgs_robust_1": 0.93, "bfgs_robust_10": 0.81, "uniform_random": 0.02}
#: The labels of the paper's simulated qualified grasps (III.A), counts.
LABEL_COUNTS = {"robust": 442_769, "loose": 1_622_521, "failed": 21_271_561}
#: The same as fractions.
LABEL_FRACTIONS = {k: v / sum(LABEL_COUNTS.values()) for k, v in LABEL_COUNTS.items()}
#: The toy problem (IV.B, Fig. 7): the network's classification error is below this.
TOY_ERROR_BELOW = 0.05
