"""Upper bound of one residual per Newton iteration for the beams alone (``python
benchmarks/probes/split_bound.py elastic|rigid [air]``): the windmill loop's quick-compiled
HLO lines as ``simulate`` builds it, and with the beams' residual left out of Newton's
residual-only evaluations (zeros of the same shapes: wrong results, the size alone).  The
difference is what a beam kernel split into intermediates and a Jacobian part, the
residual evaluated once per iteration outside the refresh branch, could save at most
(session 28 measured the bound for every term: 26 126 -> 21 094 lines, elastic in air)."""
import os
import sys

os.environ.setdefault("JFVBEAM_NO_CACHE", "1")
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from jfvbeam import _config, assembly  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _loop import windmill_loop  # noqa: E402

blades, air = sys.argv[1], "air" in sys.argv[2:]
residual = assembly.residual


def lines():
    resume, args = windmill_loop(blades, air)
    hlo = jax.jit(resume).lower(*args).compile(compiler_options=_config.options(quick=True)).as_text()
    return hlo.count("\n")


def without_beams(terms, z, batched_from=None, with_outs=False):
    """assembly.residual with the beams' element residuals and reports as zeros (Newton's
    residual-only evaluations are the calls with ``with_outs``; the beams' term, 3 nodes of 6
    unknowns, is the first)."""
    if not with_outs:
        return residual(terms, z, batched_from, with_outs)
    beams = terms[:1] if terms and terms[0].idx.shape[1] == 18 else []  # the beams' term comes first
    rest = terms[len(beams):]
    r, auxs, outs = residual(rest, z, batched_from, True)
    zeros = lambda s: jnp.zeros(s.shape, s.dtype)  # noqa: E731
    for t in beams:
        out, aux = jax.eval_shape(lambda zz: jax.vmap(t.kernel)(zz[t.idx], t.data), z)
        auxs.insert(terms.index(t), jax.tree.map(zeros, aux))
        outs.insert(terms.index(t), zeros(out))
    return r, auxs, outs


full = lines()
assembly.residual = without_beams
bound = lines()
print(f"{blades}{' in air' if air else ''}: loop {full} HLO lines; without the beams' residual-only evaluation "
      f"{bound} ({100 * (bound - full) / full:+.1f} %)")
