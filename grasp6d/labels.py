"""A grasp's label, defined once: the codes the simulation returns and the datasets store, and
the classifier's two classes.

The codes come from the Rust core (`SIM_LABEL_NAMES`): 0 failed, 1 robust, 2 loose, 3 invalid.
The classifier (paper IV.A) learns robust against failed only; its target is ``label == ROBUST``,
so its class 1 is robust and class 0 failed.
"""

from __future__ import annotations

from . import _core

#: Label names by code.
LABEL_NAMES: tuple[str, ...] = tuple(_core.SIM_LABEL_NAMES)
FAILED, ROBUST, LOOSE, INVALID = (LABEL_NAMES.index(n) for n in ("failed", "robust", "loose", "invalid"))
#: Why a grasp is invalid, by `invalid_code` (0: valid).
INVALID_NAMES: tuple[str, ...] = tuple(_core.SIM_INVALID_NAMES)
#: Why each finger stopped closing, by `finger_stop` code.
FINGER_STOP_NAMES: tuple[str, ...] = tuple(_core.SIM_FINGER_STOP_NAMES)

#: The classifier's classes: the index of each in its two logits.
FAILED_CLASS, ROBUST_CLASS = 0, 1
