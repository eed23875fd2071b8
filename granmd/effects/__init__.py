"""Effects: one physical effect per module, listed once in :data:`REGISTRY`.

The contract an effect fulfils is in :mod:`granmd.effects.base`. The engine asks
:func:`enabled_effects` which effects a scene calls for and assembles their hooks into one
kernel, in registry order (the order in which pair terms are summed and end-of-step hooks run).
"""

from __future__ import annotations

from granmd.effects.adaptive_step import AdaptiveStep
from granmd.effects.adhesion import LinearAdhesion
from granmd.effects.base import Effect, EventLog, Observable, Slots, log_event
from granmd.effects.close_cutoff import CloseCutoff
from granmd.effects.damping import PairDamping
from granmd.effects.friction import TangentialFriction
from granmd.effects.geometry_walls import GeometryWalls
from granmd.effects.gravity import Gravity
from granmd.effects.gravity_field import GravityField
from granmd.effects.hertz import HertzContact
from granmd.effects.hooke import HookeContact
from granmd.effects.kicks import RandomKicks
from granmd.effects.lj import ShiftedForceLJ
from granmd.effects.refeed import Refeed
from granmd.effects.rolling import RollingResistance
from granmd.effects.shear import LeesEdwardsShear
from granmd.effects.sinks import Sinks
from granmd.effects.slow_time_down import SlowTimeDown
from granmd.effects.stokes_drag import StokesDrag
from granmd.effects.temperature_reduction import TemperatureReduction
from granmd.effects.unclog import Unclog
from granmd.effects.wall_friction import FrictionalWalls
from granmd.effects.wall_rolling import WallRolling
from granmd.effects.walls import SiloWalls

#: Every effect granmd knows, in the order their hooks apply.
REGISTRY: list[type[Effect]] = [
    ShiftedForceLJ,
    PairDamping,
    HookeContact,
    HertzContact,
    TangentialFriction,
    RollingResistance,
    Gravity,
    GravityField,
    SiloWalls,
    FrictionalWalls,
    GeometryWalls,
    WallRolling,
    Refeed,
    Sinks,
    Unclog,
    RandomKicks,
    CloseCutoff,
    TemperatureReduction,
    SlowTimeDown,
    AdaptiveStep,
    StokesDrag,
    LinearAdhesion,
    LeesEdwardsShear,
]


def enabled_effects(scene) -> list[Effect]:
    """The effects ``scene`` calls for, in registry order."""
    return [cls() for cls in REGISTRY if cls.enabled(scene)]


def pair_reach(scene) -> float:
    """How far beyond contact the scene's pair terms act (σ): the largest ``pair_range`` of its
    enabled effects, 0 when every pair term acts within contact only."""
    return max((e.pair_range(scene) for e in enabled_effects(scene)
                if hasattr(e, "pair_range")), default=0.0)


__all__ = ["REGISTRY", "Effect", "EventLog", "Observable", "Slots", "enabled_effects",
           "log_event", "pair_reach"]
