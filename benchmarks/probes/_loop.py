"""The windmill's stepping loop as ``simulate`` builds it with its default Newton options (1 s
at dt = 0.005 s, outputs every 2 steps), for the probes that trace, lower or compile it alone
(``loop_program.py``, ``quick_compile_ab.py``, ``newton_ab.py``).  ``LOOP_OPTS='<json>'``
changes those options (e.g. ``{"linear_solver": "dense"}``); before session 28 the probes
built the loop with ``NewtonOptions()`` (full Newton)."""
import inspect
import json
import os
import sys

import jax
import jax.numpy as jnp

import jfvbeam as jf
from jfvbeam.analyses import dynamic as D
from jfvbeam.state import initial_state

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_compile import _windmill  # noqa: E402


def windmill_loop(blades, air):
    """``(resume, args)``: the loop's function and its arguments (the carry as shapes), the
    windmill as ``bench_compile.py`` builds it."""
    model, params, _ = _windmill(blades, air)
    n_steps, n_out = D._check_run("ms", 0.005, 0.6, 1.0, 2)
    st0, h = initial_state(params), jnp.float64(0.005)
    opts = inspect.signature(jf.simulate).parameters["newton_options"].default
    opts = opts._replace(**json.loads(os.environ.get("LOOP_OPTS", "{}")))
    kept = D.kept_factorization(model, opts)
    carry = jax.eval_shape(lambda p, s, hh: D._initial_carry(model, "ms", p, s, hh, kept), params, st0, h)
    go = D._runner(model, "ms", opts, 2, n_out, n_steps, 6, False, False)
    return go.resume, (params, carry, h, jnp.float64(0.6), jnp.int32(0), jnp.float64(jnp.inf), jnp.int32(n_steps))
