"""The paper's force balance (Antonyuk et al. 2009, Eq 1-11) and a synthetic high-speed camera.

SI units throughout; only :mod:`simulate.camera` knows about pixels.
"""
