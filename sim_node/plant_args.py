"""``--plant`` / ``--aircraft`` options shared by the offline tools and liepc-bringup.

:func:`add_plant_arguments` adds ``--plant kinematic|jsbsim``, ``--aircraft NAME|FILE``
and the JSBSim atmosphere options to a parser; :func:`plant_from_args` turns them into a
checked :class:`PlantChoice`, which a tool passes explicitly to
:func:`liepc_guidance.tools.simulator.simulate` (``choice=``): the tools' scenarios keep
passing their kinematic ``PlantParams`` and the choice maps them onto the airframe (the
scenario's wind becomes JSBSim's wind, the guidance gets the airframe's V, bounds, bank lag
and flyable defaults, and psi and gamma come from the velocity as the guidance node takes
them).

A choice is a small frozen dataclass, so it travels to the tools' worker processes as an
argument of their jobs (picklable under any start method); nothing is global.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from liepc_guidance.core.types import GuidanceConfig
from sim_node.backend import PLANT_KINDS, PlantSpec


@dataclass(frozen=True)
class PlantChoice:
    """Which plant the offline runs fly (``kind`` is one of :data:`PLANT_KINDS`)."""

    kind: str = "kinematic"
    aircraft: str = "c172x"
    turbulence_severity: int = 0
    turbulence_seed: int = 0

    def apply(self, config: GuidanceConfig, plant: PlantSpec
              ) -> tuple[GuidanceConfig, PlantSpec, bool]:
        """(guidance config, plant spec, angles_from_velocity) for one flight.

        ``plant`` is the run's kinematic PlantParams; kinematic keeps everything as given.
        """
        if self.kind == "kinematic":
            return config, plant, False
        from liepc_guidance.share import airframe
        from sim_node.jsbsim_plant import JSBSimParams
        frame = airframe(self.aircraft)
        spec = JSBSimParams(airframe=frame, wind=plant.wind,
                            turbulence_severity=self.turbulence_severity,
                            turbulence_seed=self.turbulence_seed,
                            noise_position=plant.noise_position, noise_angle=plant.noise_angle,
                            noise_seed=plant.noise_seed)
        return frame.configure(config), spec, True


def add_plant_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --plant, --aircraft, --turbulence and --turbulence-seed to ``parser``."""
    g = parser.add_argument_group("plant")
    g.add_argument("--plant", choices=PLANT_KINDS, default="kinematic",
                   help="plant to fly: kinematic (the paper's model, default) or jsbsim")
    g.add_argument("--aircraft", default="c172x",
                   help="--plant jsbsim: airframe name (config/airframes) or file "
                        "(default c172x)")
    g.add_argument("--turbulence", type=int, default=0, metavar="SEVERITY",
                   help="--plant jsbsim: MIL-F-8785C turbulence severity 0..7 (default 0 = off)")
    g.add_argument("--turbulence-seed", type=int, default=0, help="seed of the turbulence")


def plant_from_args(args: argparse.Namespace) -> PlantChoice:
    """The parsed plant options as a checked :class:`PlantChoice`.

    Raises ValueError (naming the option) for a bad airframe or a missing JSBSim model.
    """
    if not 0 <= args.turbulence <= 7:
        raise ValueError(f"--turbulence {args.turbulence}: needs 0..7")
    choice = PlantChoice(args.plant, args.aircraft, args.turbulence, args.turbulence_seed)
    if choice.kind == "jsbsim":
        from liepc_guidance.share import airframe
        from sim_node.jsbsim_plant import JSBSimParams
        try:
            JSBSimParams(airframe=airframe(args.aircraft))
        except ValueError as exc:
            raise ValueError(f"--aircraft {args.aircraft}: {exc}") from None
    return choice
