"""``scripts/bench.py --only contact``: the contact laws' kernels against the WCA one.

One size at area fraction 0.8, N = 65 536, granmd's own dense start (the jittered triangular
lattice of :func:`granmd.scene.initial_positions`: random insertion cannot reach φ = 0.8; the
periodic lattice holds it with every pair at least r_c apart), KE 10 per grain, dt = 0.001,
serial kernel, stepping alone (no output). Four scenes, timed in alternating rounds (each round
runs every scene once, so a change of the machine's load hits them alike), medians:

* ``wca``: the seed's WCA repulsion with its dashpot γ = 100 (``dynamics.damping``);
* ``hooke``: ``contact.model = "hooke"``, e = 0.9 for every pair (``dynamics.restitution``),
  k_n from ``contact.collision_time`` = 0.05 (50 steps of dt, the default);
* ``wca, γ = 0`` and ``hooke, e = 1``: both laws without their dashpot — the two elastic gases
  stay alike (KE 10 per grain, as many neighbour rebuilds), where γ = 100 cools the WCA
  packing within a few hundred steps and e = 0.9 keeps the hooke one hot, so the pair of rows
  compares the two laws' kernels in a like state;
* ``wca + friction``: ``wca`` with ``[friction]`` μ = 0.5, k_t and γ_t ``auto``;
* ``hooke + friction + rolling``: ``hooke`` with the same friction and rolling sds
  k_r = 500, γ_r = 2, μ_r = 0.1 (the LAMMPS cross-check's rolling numbers,
  scripts/contact_crosscheck.py).

Reported per scene: ns per particle-step, neighbour-list builds per 1 000 steps over the timed
rounds, listed pairs and contacts (pairs with r < d) per grain at the end, and the ratios
(hooke / wca ≤ 0.8 is the target; the others have none).
"""

from __future__ import annotations

N = 65536
AREA_FRACTION = 0.8
HOOKE = ('contact.model="hooke"', "dynamics.restitution=0.9", "contact.collision_time=0.05")
FRICTION = ("friction.enabled=true", "friction.mu=0.5")
ROLLING = ("friction.rolling_kr=500.0", "friction.rolling_gamma=2.0", "friction.rolling_mu=0.1")
#: name → scene keys beyond the common ones (γ = 100 for every scene: hooke ignores it when
#: dynamics.restitution is set, and 100 is the key's default, so it does not count as "both set").
SCENES = {
    "wca": (),
    "hooke": HOOKE,
    "wca, γ = 0": ("dynamics.damping=0",),
    "hooke, e = 1": ('contact.model="hooke"', "dynamics.restitution=1.0",
                     "contact.collision_time=0.05"),
    "wca + friction": FRICTION,
    "hooke + friction + rolling": HOOKE + FRICTION + ROLLING,
}
#: (numerator, denominator, target or None) of the ratio lines.
RATIOS = [("hooke", "wca", 0.8), ("hooke, e = 1", "wca, γ = 0", None),
          ("hooke + friction + rolling", "wca + friction", None)]

HEADER = ("| N = 65 536, one size, area fraction 0.8, lattice start | ns/particle-step | list "
          "builds per 1 000 steps | listed pairs per grain | contacts per grain | k_n |\n"
          "|---|---|---|---|---|---|")


def contacts_per_grain(sim) -> float:
    """2·(pairs with r < d)/N of one size at the simulation's current positions."""
    from lammps_reference import contacts_per_grain as count  # noqa: PLC0415

    sc = sim.scene
    return count(sim.positions(), (sc.system.lx, sc.system.ly), sc.cutoff)


def table_contact(args, sized_scene, alternating, steps_for) -> None:
    """Print the rows and the ratio lines (the helpers are scripts/bench.py's)."""
    from granmd.contact_numbers import normal_stiffness  # noqa: PLC0415

    scenes = {name: sized_scene(N, AREA_FRACTION, 100.0, list(extra))
              for name, extra in SCENES.items()}
    steps = args.contact_steps or steps_for(N, args.quick)
    ns, sims = alternating(scenes, steps, args)
    for name, sim in sims.items():
        sc = scenes[name]
        assert sim.initial.placement == "lattice", sim.initial.placement
        kn = "–" if sc.contact.model == "wca" else f"{normal_stiffness(sc):.1f}"
        builds = 1000.0 * sum(sim.neighbor_builds().values()) / sim.step
        print(f"| {name} | {ns[name]:.1f} | {builds:.0f} | {sim.counter('pairs') / N:.2f} | "
              f"{contacts_per_grain(sim):.2f} | {kn} |", flush=True)
    print(f"\n{steps} steps per timed run, {args.repeats} rounds after 200 untimed steps; list "
          "builds counted from the start.")
    print()
    for a, b, target in RATIOS:
        r = ns[a] / ns[b]
        verdict = "" if target is None else (
            f" — target ≤ {target:g}: {'met' if r <= target else '**missed**'}")
        print(f"- {a} / {b}: {r:.2f}{verdict}")
