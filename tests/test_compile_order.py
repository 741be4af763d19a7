"""Results do not depend on which caller compiled a kernel's helpers first.

numba compiles a function that sets no fast-math flags of its own with the flags of the
function whose compilation first reached it, and caches that machine code for every later
caller and process. A helper of the cohesive law first compiled from a test (no flags) and
one first compiled from the element kernel (contraction) rounded differently: the booked
dissipation of softening elements differed in the last bits with the cache's history. The
kernels' helpers now set their flags (``LAW_FASTMATH``, ``fastmath=False`` on the blocked
triangle loop). Each case runs in a fresh process with an empty cache of its own.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import hashlib, sys
import numpy as np
from sandrepro.elements import triangle as bk
from sandrepro.elements.cohesive import cohesive_forces
from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.materials import traction_separation as ts
from sandrepro.verify import bulk as vb

P = ts.params_array()
nodes, tri = mesh_ellipse(1.0, 1.0, 0.1)
mesh = insert_cohesive(nodes, tri)
arr = vb.bulk_arrays(nodes, tri, 63000.0, 0.22, 2.5e-9, b=(0.06, 1.2))
mid = np.zeros(tri.shape[0], np.int64)
lame = np.array([vb.lame(63000.0, 0.22)])
if sys.argv[1] == "helpers_first":  # the law's helpers and the blocked loop, no flags
    ts.mixed_mode_openings(3e-4, 2e-4, *P[:7])
    ts.damage_from_history(5e-4, 4e-4, 3e-3)
    ts.dissipated_energy_density(0.5, 4e-4, 3e-3, 0.1)
    ts.elastic_energy_density(3e-4, 2e-4, 0.5, P[0], P[1])
    bk.internal_forces(nodes.copy(), np.zeros_like(nodes), arr["tri"], arr["grad"], arr["vol"],
                       mid, lame, arr["visc"], arr["ptr"], np.zeros_like(nodes),
                       np.zeros((tri.shape[0], 2)), 1e-8, True)
rng = np.random.default_rng(4)
out = []
for scale in (2e-4, 5e-4, 1e-3):  # elastic, softening, failing
    x = mesh.nodes + scale * rng.standard_normal(mesh.nodes.shape)
    m = mesh.cohesive.shape[0]
    state = [np.zeros(m, np.uint8), np.zeros((m, 2)), np.zeros((m, 2)), np.zeros(m)]
    f = np.zeros_like(x)
    e, n = cohesive_forces(x, mesh.cohesive, state[0], state[1], state[2], P, f, state[3])
    out += [f, *state, np.array([e, n])]
const = bk.element_constants(arr["grad"], arr["vol"], mid, lame, arr["visc"])
x = nodes * (1 + 1e-3 * rng.standard_normal(nodes.shape))
v = 1e4 * rng.standard_normal(nodes.shape)
f = np.zeros_like(x)
vs = np.column_stack([rng.standard_normal(tri.shape[0]), np.abs(arr["vol"])])
sums = bk.blocked_forces(x, v, arr["tri"], const, arr["ptr"], f, vs, 1e-8)
out += [f, vs, np.array(sums)]
print(hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in out)).hexdigest())
"""


@pytest.mark.slow
def test_results_do_not_depend_on_the_first_caller_of_the_helpers(tmp_path):
    digests = {}
    for order in ("kernels_first", "helpers_first"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / order), NUMBA_NUM_THREADS="1")
        run = subprocess.run([sys.executable, "-c", SCRIPT, order], env=env,
                             capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        digests[order] = run.stdout.strip().splitlines()[-1]
    assert digests["kernels_first"] == digests["helpers_first"]
