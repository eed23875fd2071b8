"""The golden scenes: the seed configs plus the structures the refactors must not change.

Each entry is (name, scene file, overrides). ``digest_file`` reduces an output file to one
SHA-256 per dataset (dtype, shape and bytes) and the summary, counter and neighbour attributes, so
the golden test can name the first dataset that differs. The checkpoint group is left out: it is
the engine's internal state layout (its bit-exact round trip is tested by tests/test_resume.py);
what a run *produces* — frames, observables, histograms, events, summary — is all in.
"""

from __future__ import annotations

import hashlib

import h5py
import numpy as np

SCENES = [
    ("default", "configs/default.toml", ["run.steps=3000"]),
    ("kicks", "configs/kicks.toml", ["run.steps=3000"]),
    ("silo", "configs/silo.toml", ["run.steps=4000"]),
    ("cooling", "configs/cooling.toml", ["run.steps=6000"]),
    ("sorted_2048", "configs/default.toml",
     ["system.n_particles=2048", "system.lx=80", "system.ly=80", "neighbors.sort_from=1024",
      "dynamics.damping=10", "run.steps=400", "output.steps_per_display=50",
      "output.observables_every=10"]),
    ("adaptive_silo_kicks", "configs/silo.toml",
     ["kicks.enabled=true", "kicks.desired_ke=2.0", "dynamics.adaptive=true",
      "dynamics.damping=20", "run.steps=3000", "output.steps_per_display=10"]),
    ("safeguards", "configs/kicks.toml",
     ["safeguards.close_cutoff=true", "safeguards.temperature_reduction=true",
      "safeguards.slow_time_down=true", "safeguards.close_distance=0.75",
      "safeguards.ke_factor=2.0", "dynamics.damping=1", "kicks.desired_ke=20", "run.steps=3000",
      "output.steps_per_display=10"]),
    ("shifted_force_1.5", "configs/kicks.toml",
     ["system.cutoff_factor=1.5", "run.steps=2000", "output.steps_per_display=10"]),
]

SKIP = ("/granmd/checkpoint",)
SCENE_TOML = "/parameters/scene_toml"
#: Scene keys added since the reference, at their defaults: the stored scene TOML is digested
#: without them when it holds them at that default (a new key at its default changes no
#: trajectory; at another value it stays in, and the scene differs).
ADDED_KEYS = {"initial.relax": False, "dynamics.restitution": 0.0,
              "dynamics.restitution_speed": 0.0, "grains.dispersity": "mono",
              "grains.size_ratio": 1.4, "grains.small_fraction": 0.5, "grains.min": 0.8,
              "grains.max": 1.2, "grains.spread": 0.2, "grains.mass": "area",
              "friction.enabled": False, "friction.mu": 0.5, "friction.kt": "auto",
              "friction.gamma_t": "auto", "friction.inertia_factor": 0.5,
              "silo.wall_friction": 0.0, "silo.unclog": False, "silo.unclog_after": 10.0,
              "silo.unclog_radius": 3.0, "silo.unclog_energy": 2.0,
              "contact.model": "wca", "contact.kn": "auto", "contact.collision_time": 0.05,
              "contact.limit_damping": False, "friction.model": "linear_history",
              "friction.rolling_mu": 0.0, "friction.rolling_kr": 0.0,
              "friction.rolling_gamma": 0.0, "adhesion.max_force": 0.0,
              "adhesion.stiffness": 0.0, "drag.coefficient": 0.0, "shear.enabled": False,
              "shear.rate": 0.01, "shear.pressure": 0.0, "shear.pressure_time": 10.0,
              "shear.start": "ramp", "gravity.g": 0.0, "gravity.angle": 0.0,
              "output.contacts_every": 0, "initial.protocol": "insert",
              "initial.force_tolerance": 1e-3, "initial.compression_rate": 1e-3,
              "initial.compression_drag": 1.0, "initial.region": [], "hopper.enabled": False,
              "hopper.half_angle": 90.0, "hopper.outlet": 6.0, "hopper.outlet_height": 2.0,
              "hopper.source_height": 4.0, "hopper.wall_friction": 0.0,
              "hopper.obstacle_radius": 0.0, "hopper.obstacle_height": 3.0}
ATTR_GROUPS = ("/granmd/summary", "/granmd/counters", "/granmd/neighbors")


def _attr_text(value) -> str:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return repr(value.tolist())
    if isinstance(value, (np.generic, float, int)):
        return repr(np.asarray(value).item())
    return str(value)


def as_of_reference(scene_toml: str) -> str:
    """The scene TOML without the :data:`ADDED_KEYS` that hold their defaults."""
    import tomllib

    import tomli_w

    doc = tomllib.loads(scene_toml)
    for key, default in ADDED_KEYS.items():
        section, name = key.split(".")
        if name in doc.get(section, {}) and doc[section][name] == default:
            del doc[section][name]
            if not doc[section]:  # a section added whole, at its defaults
                del doc[section]
    return tomli_w.dumps(doc)


def digest_file(path: str) -> dict[str, str]:
    """{dataset path: sha256 of dtype, shape and bytes} plus {group@attr: value text}."""
    out: dict[str, str] = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            full = "/" + name
            if any(full.startswith(s) for s in SKIP):
                return
            if isinstance(obj, h5py.Dataset):
                data = obj[()]
                h = hashlib.sha256()
                if full == SCENE_TOML:
                    text = data.decode() if isinstance(data, bytes) else str(data)
                    h.update(as_of_reference(text).encode())
                elif isinstance(data, bytes):
                    h.update(data)
                elif isinstance(data, str):
                    h.update(data.encode())
                else:
                    arr = np.asarray(data)
                    h.update(str(arr.dtype).encode() + repr(arr.shape).encode())
                    h.update(np.ascontiguousarray(arr).tobytes())
                out[full] = h.hexdigest()

        f.visititems(visit)
        for group in ATTR_GROUPS:
            if group in f:
                for k, v in f[group].attrs.items():
                    out[f"{group}@{k}"] = _attr_text(v)
    return out
