"""Sect. 3.1-3.2 of the paper, prediction: the trunk trajectory of an observation window (the LCE
line of eq. 7 and its branches round obstacles, eq. 6) and the target's intent (eq. 8-13), which
sets the sampling number and the prediction window."""
