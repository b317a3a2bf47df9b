"""The windmill's stepping loop as ``simulate`` builds it with its default Newton options (1 s
at dt = 0.005 s, outputs every 2 steps), for the probes that trace, lower or compile it alone
(``loop_program.py``, ``quick_compile_ab.py``, ``newton_ab.py``).  ``LOOP_OPTS='<json>'``
changes those options (e.g. ``{"linear_solver": "dense"}``); before session 28 the probes
built the loop with ``NewtonOptions()`` (full Newton).  Also the two timing patterns of the A/B
probes: :func:`compile_rotated` (quick compilations of several variants in a rotating order,
``quick_compile_ab.py``, ``newton_ab.py``) and :func:`time_interleaved` (runs of several
variants interleaved, ``newton_ab.py``, ``quick_code_ab.py``)."""
import inspect
import json
import os
import sys
import time

import jax
import jax.numpy as jnp

import jfvbeam as jf
from jfvbeam import _config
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


def compile_rotated(lowered, options, rounds, after=None):
    """Each variant's lowered program ``lowered[i]`` compiled quick (``_config.options(quick=True)``
    with ``options[i]`` on top) once a round for ``rounds`` rounds, round ``r`` starting at variant
    ``r % n`` and with ``xla_debug_buffer_assignment_show_max`` at ``15 + r`` (a new key: no
    executable reused); ``after(r, i, exe)``, untimed, follows each compilation.  Per variant,
    the (CPU s, wall s) of each of its compilations, in round order."""
    n, times = len(lowered), [[] for _ in lowered]
    for r in range(rounds):
        for i in [(r + j) % n for j in range(n)]:
            o = dict(_config.options(quick=True), **options[i])
            o["xla_debug_buffer_assignment_show_max"] = 15 + r
            c, w = time.process_time(), time.perf_counter()
            exe = lowered[i].compile(compiler_options=o)
            times[i].append((time.process_time() - c, time.perf_counter() - w))
            if after:
                after(r, i, exe)
    return times


def time_interleaved(calls, rounds, rotate=True):
    """Each of ``calls`` (functions of no arguments) called once a round for ``rounds`` rounds,
    round ``r`` starting at call ``r % n`` if ``rotate``, else always at the first.  Per call,
    the CPU s (process time) of each of its calls, in round order."""
    n, times = len(calls), [[] for _ in calls]
    for r in range(rounds):
        for i in [((r if rotate else 0) + j) % n for j in range(n)]:
            c = time.process_time()
            calls[i]()
            times[i].append(time.process_time() - c)
    return times
