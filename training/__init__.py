"""The spiking PID: the network (``training.snn``), the Crazyflie-faithful reference PID, datasets and
µSD-log reading (``training.data``), BPTT training, evaluation, export and the paper's analyses.

This package is usable on its own: it never imports ``groundstation`` nor any UI library.
"""
