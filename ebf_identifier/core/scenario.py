"""Scenarios: one experiment of the thesis, as a ROS 2 parameter file.

A scenario file is an ordinary ``--params-file`` for every node of the graph: all its
parameters sit under the wildcard section ``/**: ros__parameters:``, so the plant simulator,
the identifier and the recorder read the same file. Nested maps become dotted names, as
rcl's YAML parser makes them (``identifier: {C: ...}`` is ``identifier.C``)::

    /**:
      ros__parameters:
        scenario: {name: ebf_sinusoid, description: ..., thesis: ...}
        plant: {model: ebf_stol, thrust_input: T, pitch_sign: S}
        program: {kind: sinusoid, input: 0, amplitude: [0.1], period: 20.0}
        simulation: {dt: 0.01, duration: 100.0, integrator: hamming}
        identifier:
          integrator: hamming
          C: [...]              # n*n values, row-major
          P: [...]
          Gamma: [...]
          Lambda: [...]         # n*m values
          G0: []                # empty: the plant's linearisation at the reference
          H0: []
          initial: {names: [g11], values: [0.0]}   # overrides of single G0/H0 elements
          vary: [g11, g22, g32]
          error_floor: [...]    # n values, units of the states
          schedules: [gamma_11] # names; each one's bands below (the nav2 plugin pattern)
          schedule:
            gamma_11: {key: x1, lower: [0.0, 5.0], values: [0.1, 0.01]}

:func:`from_parameters` turns the flat ``{dotted name: value}`` dict -- from a node or from a
file -- into a validated :class:`Scenario`: the schema
(:mod:`ebf_identifier.core.schema`: every parameter's type, default, description, and which
may change while running) checks types as rclpy does, then one builder per section
(:mod:`ebf_identifier.core.build`) makes the plant, the program and the identifier's
configuration, whose constructors hold the rules. Every error is one
:class:`~ebf_identifier.core.errors.ConfigError` naming the parameter, the expected and the
actual value.

Reading and writing files (YAML, the shipped scenarios of ``config/``) is not the core's
job: :mod:`ebf_identifier.io.scenario_file` does it.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from ebf_identifier.core.build import build_estimator
from ebf_identifier.core.build import build_identifier
from ebf_identifier.core.build import build_method
from ebf_identifier.core.build import build_plant
from ebf_identifier.core.build import build_program
from ebf_identifier.core.build import build_simulation
from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.clock import steps
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.linearize import jacobians
from ebf_identifier.core.plants import make_plant
from ebf_identifier.core.programs import make_program
from ebf_identifier.core.schema import typed_values
from ebf_identifier.core.sensors import sensors_of

__all__ = ['Scenario', 'from_parameters']


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """One validated experiment: plant, program, timing and identifier configuration.

    Build it with :func:`~ebf_identifier.io.scenario_file.load_scenario` or
    :func:`from_parameters`; ``parameters`` keeps the flat parameter dict it came from (to
    write it back, e.g. into a bag). The sample step is held once, as integer ns
    (``dt_ns``, from the user's ``simulation.dt`` in s; :mod:`~ebf_identifier.core.clock`).
    """

    name: str
    description: str
    thesis: str
    plant_model: str
    plant_params: dict
    program_kind: str
    program_params: dict
    dt_ns: int
    duration: float
    plant_integrator: str
    identifier: IdentifierConfig
    A: np.ndarray
    B: np.ndarray
    parameters: dict = field(repr=False)

    @property
    def dt(self) -> float:
        """The sample step, s (:func:`~ebf_identifier.core.clock.seconds` of ``dt_ns``, the
        step itself)."""
        return seconds(self.dt_ns)

    @property
    def samples_total(self) -> int:
        """Samples of the program, k = 0 .. duration/dt (whole steps of ``dt_ns``)."""
        return steps(ns(self.duration), self.dt_ns) + 1

    def make_plant(self):
        """A new plant object of this scenario."""
        return make_plant(self.plant_model, **self.plant_params)

    def make_program(self, plant=None):
        """A new control program object of this scenario."""
        plant = plant or self.make_plant()
        return make_program(self.program_kind, u_ref=plant.u_ref, **self.program_params)

    def make_sensors(self):
        """The sensor model of the published samples (:mod:`.sensors`; off by default)."""
        plant = self.make_plant()
        return sensors_of(self.parameters, plant.n, plant.m, self.dt)

    def make_identifier(self, config=None, samples_total: int | None = None):
        """A new estimator (``identifier.method``; the Lyapunov identifier by default) with
        this scenario's configuration (or ``config``) and linear model."""
        return build_estimator(self.parameters, config or self.identifier, A=self.A, B=self.B,
                               samples_total=samples_total)

    def with_parameters(self, **changes) -> 'Scenario':
        """A copy with dotted-name parameters changed (``**{'identifier.Gamma': [...]}``)."""
        flat = dict(self.parameters)
        flat.update(changes)
        return from_parameters(flat)


def from_parameters(flat: dict) -> Scenario:
    """Validate flat scenario parameters and build the :class:`Scenario`.

    :param flat: ``{dotted name: value}``, from a parameter file or a node's parameters.
    :raises ConfigError: unknown or missing key, wrong type, shape, range or definiteness;
        ``.parameter`` names the parameter.
    """
    values = typed_values(flat)
    simulation = build_simulation(values)
    plant_params, plant = build_plant(values)
    A, B = jacobians(plant, plant.x_ref, plant.u_ref)
    program_params = build_program(values, plant)
    config = build_identifier(values, A, B)
    build_method(values)                                        # validates identifier.method
    sensors_of(values, plant.n, plant.m, seconds(simulation['dt_ns']))   # sensors.*
    return Scenario(
        **simulation, description=values['scenario.description'],
        thesis=values['scenario.thesis'], plant_model=values['plant.model'],
        plant_params=plant_params, program_kind=values['program.kind'],
        program_params=program_params, identifier=config, A=A, B=B, parameters=values)
