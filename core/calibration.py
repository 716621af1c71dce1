"""Constants that controllers take from the cellular automaton itself, measured, not guessed.

The measurement is an experiment of the lab (:mod:`app.lab.calibration`, run with
``python -m app.lab.calibration``); this module holds only its result, so that the model
does not depend on the experiment.

SOC constant
------------
``SOC_SATURATION_FLOW_VEH_S`` is the unweighted mean of the fast-only (f = 0) and slow-only
(f = 1) saturation flows. Reason: the SOC agent does not know the class mix; the paper's SOC
model uses the free-flow speed 1.5 cells/s, the unweighted mean of the two classes' 1.8 and
1.2 cells/s, so the saturation flow is taken the same way (not the f = 0.2 value of the
paper's experiments).
"""

# Measured with `.venv/bin/python -m app.lab.calibration` (seeds 1-10, warm-up 60 s, window 900 s,
# 1000-vehicle standing queue, permanent green; see app/lab/calibration.py), per lane:
#   f = 0   (fast only): 0.3537 veh/s ± 0.0035 (95 % CI over seeds) = 1273 veh/h
#   f = 0.2            : 0.2553 veh/s ± 0.0052                     =  919 veh/h
#   f = 0.5            : 0.1785 veh/s ± 0.0053                     =  643 veh/h
#   f = 1   (slow only): 0.1184 veh/s ± 0.0023                     =  426 veh/h
#   constant = (0.35367 + 0.11844) / 2 = 0.2361 veh/s ± 0.0021     =  850 veh/h
SOC_SATURATION_FLOW_VEH_S = 0.2361
# 95 % CI half-width of the constant: sqrt(0.0035² + 0.0023²) / 2 (the tests use it as tolerance).
SOC_SATURATION_FLOW_CI95 = 0.0021


