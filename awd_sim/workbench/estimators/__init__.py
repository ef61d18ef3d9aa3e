"""Estimators: the hypotheses, the parameter fit and its knobs, the calibrations (chosen parameters, lateral)
and a part's own diagnosis."""
