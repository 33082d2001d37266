"""The model as data and maths (the bottom layer: imports no other bvphys package).

``params`` (vehicle, noise and physics constants, the step count), ``stimulus`` (S, its
gradient and Hessian), ``sensors`` (eqs. 1-2), ``controllers`` (F, F', F'': the naive
line and the RBF of eq. 6), ``drive`` (the unicycle), ``sde`` (the coefficients of
eqs. 3-5), ``obstacles`` (shapes as geometry), ``world`` (`World`, the loss
criterion).
"""

from bvphys.model.controllers import Connection, LinearController, RBFBatch, RBFController
from bvphys.model.obstacles import Box, Circle, Obstacle, Polygon, Segment
from bvphys.model.params import NoiseParams, PhysicsParams, VehicleParams
from bvphys.model.protocol import Controller, Start
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World, heading_ok

__all__ = [
    "Box",
    "Circle",
    "Connection",
    "Controller",
    "LinearController",
    "NoiseParams",
    "Obstacle",
    "PhysicsParams",
    "Polygon",
    "RBFBatch",
    "RBFController",
    "Segment",
    "Source",
    "Start",
    "Stimulus",
    "VehicleParams",
    "World",
    "heading_ok",
]
