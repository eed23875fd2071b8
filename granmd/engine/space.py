"""Boundary conditions as a pair of jitted functions: the pair displacement and the wrap.

As in jax-md's ``space`` module: a periodic box uses the minimum image, a closed box (the silo)
the plain difference. Both are chosen at compile time; the box edges are run-time numbers.
The neighbour radius is validated to be below half the box, so one image correction suffices.
"""

from granmd.jit import jit


def make_space(periodic: bool):
    """Return ``(displacement, wrap)`` for a periodic or a closed box.

    ``displacement(xi, yi, xj, yj, lx, ly) -> (dx, dy)`` is r_i − r_j, minimum image when
    periodic; ``wrap(x, y, lx, ly) -> (x, y)`` folds a position back into [0, L) when periodic
    and returns it unchanged otherwise (walls handle the closed box).
    """
    if periodic:

        @jit(inline="always")
        def displacement(xi, yi, xj, yj, lx, ly):
            dx = xi - xj
            dy = yi - yj
            if dx > 0.5 * lx:
                dx -= lx
            elif dx < -0.5 * lx:
                dx += lx
            if dy > 0.5 * ly:
                dy -= ly
            elif dy < -0.5 * ly:
                dy += ly
            return dx, dy

        @jit(inline="always")
        def wrap(x, y, lx, ly):
            if x >= lx:
                x -= lx
            elif x < 0.0:
                x += lx
            if y >= ly:
                y -= ly
            elif y < 0.0:
                y += ly
            return x, y

    else:

        @jit(inline="always")
        def displacement(xi, yi, xj, yj, lx, ly):
            return xi - xj, yi - yj

        @jit(inline="always")
        def wrap(x, y, lx, ly):
            return x, y

    return displacement, wrap
