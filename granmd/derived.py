"""Numbers derived from a scene, resolved once before its kernel is built.

A scene may give a number by what it does rather than by its value: ``dynamics.restitution``
for the WCA contact (γ is found by the kernel's own two-grain runs, granmd/restitution/),
``contact.kn = "auto"`` (from ``contact.collision_time``, granmd/contact_numbers.py). The
effects read plain numbers: :func:`resolve` returns the scene with those numbers in place —
the WCA dashpot's γ as ``dynamics.damping`` (restitution then 0; ``restitution_speed`` kept,
friction's automatic k_t is taken at it), hooke's and hertz's k_n as ``contact.kn`` — so that
nothing below the engine runs a kernel or imports the simulation. The scene the user gave stays
what the run records; the resolved one builds the kernel and fills ``prm``. Hooke and hertz keep
their restitution: it sets each pair's dashpot (with the pair's own mass) in the kernel.
"""

from __future__ import annotations


def resolve(scene):
    """``scene`` with its derived numbers resolved (the same object when there are none)."""
    d, c = scene.dynamics, scene.contact
    update = {}
    if c.model == "wca" and d.restitution > 0.0:
        from granmd.restitution import damping_gamma

        update["dynamics"] = d.model_copy(update={"damping": damping_gamma(scene),
                                                  "restitution": 0.0})
    if c.model != "wca" and c.kn == "auto":
        from granmd.contact_numbers import normal_stiffness

        update["contact"] = c.model_copy(update={"kn": normal_stiffness(scene)})
    return scene.model_copy(update=update) if update else scene


def is_resolved(scene) -> bool:
    """Whether ``scene`` has no number left to derive."""
    return not ((scene.contact.model == "wca" and scene.dynamics.restitution > 0.0)
                or (scene.contact.model != "wca" and scene.contact.kn == "auto"))
