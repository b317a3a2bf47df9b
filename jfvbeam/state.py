"""The configuration state carried between load or time steps (updated Lagrangian)."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .model import LoadParams, Params
from .rotations import rotation_delta_from_g


class State(NamedTuple):
    """Last converged configuration: the reference for the next step's increments.

    ``x`` (N, 3) node positions (m); ``R`` (N, 3, 3) node rotation matrices (the node
    frame's axes in the global frame); per beam evaluation point the section frame
    ``sec_R`` (E, 2, 3, 3), strains ``sec_eps`` (E, 2, 3) and curvatures ``sec_kap``
    (E, 2, 3, 1/m) in the section frame; ``loads`` the loads applied at this state.
    """

    x: jnp.ndarray
    R: jnp.ndarray
    sec_R: jnp.ndarray
    sec_eps: jnp.ndarray
    sec_kap: jnp.ndarray
    loads: LoadParams


def initial_state(params: Params) -> State:
    """Stress-free initial state: the built geometry with no load applied.  The zeros are
    numpy arrays: made outside a trace, a ``jnp`` array of a new shape would compile a
    program of its own (tens of ms each, on a model's first call)."""
    E = params.beams.stiffness.shape[0]
    return State(
        x=params.nodes.position,
        R=params.nodes.orientation,
        sec_R=params.beams.orientation,
        sec_eps=np.zeros((E, 2, 3)),
        sec_kap=np.zeros((E, 2, 3)),
        loads=LoadParams(*(np.zeros(np.shape(a)) for a in params.loads)),
    )


def advance(state: State, q, sections, loads: LoadParams) -> State:
    """The converged configuration ``state + q`` becomes the new reference.

    ``q`` (N, 6): displacements and incremental rotation parameters; ``sections``: the
    beam section report of the converged residual evaluation.
    """
    g = q[:, 3:]
    R = state.R + rotation_delta_from_g(g) @ state.R
    if sections is None:  # no beams
        return state._replace(x=state.x + q[:, :3], R=R, loads=loads)
    return State(
        x=state.x + q[:, :3],
        R=R,
        sec_R=sections.R,
        sec_eps=sections.psi[..., :3],
        sec_kap=sections.psi[..., 3:],
        loads=loads,
    )
