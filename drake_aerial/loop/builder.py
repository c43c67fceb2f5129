"""LoopBuilder: the closed loop under construction, a DiagramBuilder with a bus of named
output ports that the steps of the registry (drake_aerial.loop.registry) publish, read
and replace, the loggers they ask for, and the options the features settle before any
system is added. docs/design.md, "Adding a feature", describes the bus."""

from __future__ import annotations

import typing
from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

#: The loggers the builder added before it was split into features, in that order (the
#: committed diagrams show it); a logger not named here comes after them, in the order
#: the steps asked for it.
LOGGED_FIRST = (
    "plant_state", "command", "applied", "rotor_thrust_commands", "allocation_status",
    "rotor_thrusts", "shape_diagnostics", "disturbance", "R_WE_desired", "p_WE_desired",
    "wrench_estimate", "force_loop", "contact_force_W", "contact_force_true_W",
    "tool_tip_W")


@dataclass
class LoopOptions:
    """What the steps agree on before any system is added: each feature's ``configure``
    sets what it changes in the blocks of others, which read these when they are added.
    """
    #: The actuators' delay and lag (a rotor platform: no lag, the motors lag F0, tau0).
    actuators: object
    #: The channels the lag compensator acts on (a boolean mask; None: every one).
    lead_channels: typing.Optional[np.ndarray] = None
    #: The laws read the wrench observer's estimate (compensation) ...
    compensated: bool = False
    #: ... and cancel its force f_hat (compensation.force_observer).
    force_feedforward: bool = False
    #: The locked law holds its integral on the allocation's status (a rotor platform).
    anti_windup: bool = False
    #: (loop) -> the system from the actuators' output to the plant's inputs; None: the
    #: ideal wrench's InputMapping (a rotor platform: the rotors' Propeller).
    input_mapping: typing.Optional[typing.Callable] = None
    #: The plant keeps a model file's collision geometry (a world to touch).
    contact: bool = False


class LoopBuilder:
    """A DiagramBuilder, the resolved scenario it builds (``resolved``: what
    ``drake_aerial.scenario.resolve`` derives, read, never re-derived), and:

    - the bus: named output ports. ``publish`` a new entry, ``port`` reads one now,
      ``replace`` puts a new port in its place (returning the one it replaces, which the
      replacing block reads), ``subscribe`` wires an input port to an entry's final
      port when the loop is wired (``wire``), after every step could replace it;
    - ``parts``: named handles on the systems and the start (what the ClosedLoop
      exposes);
    - ``log``: the output ports to log, named;
    - ``add_to_plant``: what a feature adds to the plant before it is finalized;
    - ``options`` (LoopOptions), settled by the features' ``configure``.
    """

    def __init__(self, builder, resolved, *, meshcat=None, make_controller=None,
                 within_bounds=None):
        self.builder = builder
        self.resolved = resolved
        self.scenario = resolved.scenario
        #: A pydrake.geometry.Meshcat to draw the run in, or None.
        self.meshcat = meshcat
        #: The paper's cascade controller's class (the runner's: simulation.diagram's
        #: CascadeController, whose shape law stops a diverged run).
        self.make_controller = make_controller
        #: (x, p_d) -> whether the state is inside the bounds of a run that goes on: the
        #: fused controller's divergence check (the runner's simulation.divergence's
        #: within_bounds, which the cascade's shape law checks too); None: no check.
        self.within_bounds = within_bounds
        self.options = LoopOptions(actuators=resolved.scenario.actuators)
        self.parts: dict[str, object] = {}
        self.plant_additions: list[typing.Callable] = []
        self._bus: dict[str, object] = {}
        self._subscribers: list[tuple[str, object]] = []
        self._logged: dict[str, object] = {}

    def add(self, name: str, system):
        """Adds ``system`` named ``name`` to the builder and to ``parts``."""
        self.parts[name] = self.builder.AddNamedSystem(name, system)
        return self.parts[name]

    def connect(self, output_port, input_port) -> None:
        self.builder.Connect(output_port, input_port)

    def publish(self, name: str, port) -> None:
        """A new bus entry."""
        if name in self._bus:
            raise RuntimeError(f"the bus already has {name!r} (replace it instead)")
        self._bus[name] = port

    def replace(self, name: str, port):
        """Puts ``port`` in the place of the entry ``name``; returns the port it replaces
        (the replacing block's input, typically)."""
        previous = self.port(name)
        self._bus[name] = port
        return previous

    def has(self, name: str) -> bool:
        return name in self._bus

    def port(self, name: str):
        """The entry ``name`` as it is now."""
        if name not in self._bus:
            raise KeyError(f"nothing on the loop's bus is named {name!r} (it has: "
                           f"{', '.join(self._bus)})")
        return self._bus[name]

    def port_or_zero(self, name: str, size: int, system_name: str):
        """The entry ``name``; when no step published it, a zero source of ``size``
        named ``system_name``, published as ``name``."""
        if name not in self._bus:
            source = self.add(system_name, ConstantVectorSource(np.zeros(size)))
            self.publish(name, source.get_output_port())
        return self._bus[name]

    def subscribe(self, name: str, input_port) -> None:
        """Wires the entry ``name`` to ``input_port`` when the loop is wired."""
        self._subscribers.append((name, input_port))

    def wants(self, name: str) -> bool:
        """Whether a step subscribed to ``name`` (so that a later step publishes it)."""
        return any(wanted == name for wanted, _ in self._subscribers)

    def log(self, name: str, port=None) -> None:
        """Logs ``port`` as ``name`` (None: the bus entry ``name`` as it is when the
        loggers are added)."""
        self._logged[name] = port

    def add_to_plant(self, addition: typing.Callable) -> None:
        """``addition(plant, names)`` runs on the plant before it is finalized."""
        self.plant_additions.append(addition)

    def subscribe_inputs(self, system, rename: dict | None = None) -> None:
        """Subscribes every input port of ``system`` to the bus entry of its name (or of
        ``rename[its name]``)."""
        rename = rename or {}
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            self.subscribe(rename.get(port.get_name(), port.get_name()), port)

    def wire(self) -> None:
        """Connects every subscription to its entry's final port."""
        for name, input_port in self._subscribers:
            self.builder.Connect(self.port(name), input_port)
        self._subscribers = []

    def add_loggers(self) -> dict:
        """The loggers of every logged port (``log_<name>``, at the scenario's log
        period, LOGGED_FIRST first); returns {name: VectorLogSink}."""
        rank = {name: i for i, name in enumerate(LOGGED_FIRST)}
        loggers = {}
        for name in sorted(self._logged, key=lambda name: rank.get(name, len(rank))):
            port = self._logged[name]
            logger = LogVectorOutput(self.port(name) if port is None else port,
                                     self.builder, self.scenario.log_period)
            logger.set_name(f"log_{name}")
            loggers[name] = logger
        return loggers
