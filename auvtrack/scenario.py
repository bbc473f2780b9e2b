"""The paper's scenario (section V): the five components, their connections and values.

The SSP files in ``ssp/paper/`` are generated from this module by ``python -m auvtrack.ssd``
(and a test checks that they are up to date).
"""
from __future__ import annotations

import math

NAME = "PaperScenario"
START_TIME = 0.0
STOP_TIME = 1440.0          # one target lap [s]
STEP_SIZE = 0.1             # macro step [s]

# instance names; each runs resources/<instance>.fmu unless a variant says otherwise
COMPONENTS = ("Target", "Vehicle", "Sonar", "Estimator", "Controller")

# SSP variants: folder under ssp/ (and <name>.ssp in the build) -> {instance: FMU model}
VARIANTS = {
    "paper": {},
    "paper_ekf": {"Estimator": "EkfEstimator"},     # the EKF in the Estimator's place
}

# components whose FMU our master runs in a worker process of its own, in parallel with
# the others, when the machine has a core for each (an SSD annotation; docs/performance.md):
# the UKF costs about 55 of the 75 us per step that the components compute
OWN_PROCESS = {"paper": ("Estimator",)}

# (start element, start connector, end element, end connector)
CONNECTIONS = (
    ("Target", "x", "Sonar", "target_x"),
    ("Target", "y", "Sonar", "target_y"),
    ("Vehicle", "x", "Sonar", "auv_x"),
    ("Vehicle", "y", "Sonar", "auv_y"),
    ("Vehicle", "psi", "Sonar", "auv_psi"),
    ("Sonar", "range", "Estimator", "range"),
    ("Sonar", "bearing", "Estimator", "bearing"),
    ("Sonar", "valid", "Estimator", "valid"),
    ("Sonar", "ping_count", "Estimator", "ping_count"),
    ("Sonar", "sensor_x", "Estimator", "sensor_x"),
    ("Sonar", "sensor_y", "Estimator", "sensor_y"),
    ("Sonar", "sensor_psi", "Estimator", "sensor_psi"),
    ("Estimator", "x", "Controller", "target_x"),
    ("Estimator", "y", "Controller", "target_y"),
    ("Estimator", "initialized", "Controller", "target_valid"),
    ("Vehicle", "x", "Controller", "x"),
    ("Vehicle", "y", "Controller", "y"),
    ("Vehicle", "psi", "Controller", "psi"),
    ("Vehicle", "r", "Controller", "r"),
    ("Controller", "F", "Vehicle", "F"),
    ("Controller", "T", "Vehicle", "T"),
)

# Section V: tracking strategy distances [m]
LIMIT_DISTANCE, DESIRED_DISTANCE, SONAR_RANGE = 20.0, 40.0, 60.0

# Parameter values written inline into the SSD (component -> name -> value)
INLINE_PARAMETERS = {
    "Target": {"center_x": 300.0, "center_y": 200.0, "radius": 100.0,
               "angular_rate": math.pi / 720.0, "phase": 0.0},
    "Sonar": {"sigma_range": 0.5, "sigma_bearing": math.radians(1.0),
              "max_range": SONAR_RANGE, "sample_period": 0.1, "seed": 1},
    "Estimator": {"sigma_range": 0.5, "sigma_bearing": math.radians(1.0)},
    "Controller": {"limit_distance": LIMIT_DISTANCE, "desired_distance": DESIRED_DISTANCE,
                   "sonar_range": SONAR_RANGE},
}

# The paper's initial conditions, written to initial_conditions.ssv and bound to the Vehicle:
# start (270, 310), psi = arctan(10/-30) pointing at the target's start (300, 300),
# at rest relative to the water, current U_c = 0.1 m/s towards psi_c = pi/4.
INITIAL_CONDITIONS = {
    "x0": 270.0, "y0": 310.0, "psi0": math.atan2(-10.0, 30.0),
    "u_r0": 0.0, "v_r0": 0.0, "r0": 0.0,
    "current_speed": 0.1, "current_direction": math.pi / 4.0,
}
INITIAL_CONDITIONS_FILE = "initial_conditions.ssv"

# What the paper claims (section V), checked by auvtrack.claims
SETTLING_TIME = 60.0                        # claims hold from this time on [s]
DISTANCE_BAND = (30.0, 50.0)                # Fig. 9 [m]
HEADING_ERROR_MAX = math.radians(2.0)       # Fig. 8 [rad]
