"""A cohesive element deleted under compression: the face contact takes over its load.

Units: mm, N, MPa, t, s. A small particle patch (insert_cohesive on a 0.5 mm disc mesh)
with one interior element pressed shut by ``delta``; it is deleted while the rest of
the patch stays glued. The two faces must contact at once (direct-glue exclusion,
not whole glue groups) and, with the hand-over of ``wheel_rail.refresh_surfaces``, the
two passes together must give the element's compressive nodal force ``k_n w delta`` back,
at the faces' full penalty from then on; the compression energy is booked as handed over
(``wheel_rail.hand_over_compression``) and what the stiffer pairs do not store as
dissipated by the hand-over (``E_contact_offset``).
"""

from __future__ import annotations

import numpy as np
import pytest

from sandrepro import contact as C
from sandrepro.geometry.cohesive_insertion import insert_cohesive
from sandrepro.geometry.particles import mesh_ellipse
from sandrepro.solver import wheel_contact

K_N = 63000.0


def patch_with_pressed_face(delta=1e-3):
    nodes, tri = mesh_ellipse(0.5, 0.5, 0.1)
    mesh = insert_cohesive(nodes, tri)
    x = mesh.nodes.copy()
    # the interior element nearest the centre, both end vertices interior
    mid = 0.5 * (x[mesh.cohesive[:, 0]] + x[mesh.cohesive[:, 1]])
    e = int(np.argmin(np.hypot(mid[:, 0], mid[:, 1])))
    top = mesh.cohesive_triangles[e, 1]
    c = mesh.cohesive[e]
    t = x[c[1]] - x[c[0]]
    t /= np.linalg.norm(t)
    n = np.array([-t[1], t[0]])  # bottom -> top
    x[mesh.triangles[top]] -= delta * n  # top triangle pushed into the bottom one
    return mesh, x, e


def patch_contact(mesh, x):
    """The patch's contact: its faces (all intact), the cohesive k_n as pressure penalty."""
    on, mu = C.default_class_tables(0.5)
    cd = C.contact_data(
        node_class=np.ones(mesh.n_nodes, np.int64), segments=C.particle_segments(mesh),
        contact_on=on, mu_matrix=mu, capture=0.03, ext_tol=0.005, skin=0.02,
        n_cohesive=mesh.n_cohesive, coef_seg=np.full(mesh.n_nodes, K_N),
        mu_node=np.full(mesh.n_nodes, 0.5),
    )
    wheel_contact.refresh_surfaces(x, mesh.cohesive, np.zeros(mesh.n_cohesive, np.bool_), cd,
                                   K_N, 1.0)
    return cd


def contact_force(cd, x, with_dissipation=False):
    f = np.zeros_like(x)
    pen, n, _, e_pen, _, d_fric = C.segment_contact_step(
        x, np.zeros_like(x), 1e-9, cd, True, f, np.ones(x.shape[0]))
    return (f, pen, n, e_pen, d_fric) if with_dissipation else (f, pen, n, e_pen)


@pytest.mark.parametrize("delta", [2e-4, 1e-3])
def test_face_deleted_under_compression_keeps_its_load_and_energy(delta):
    mesh, x, e = patch_with_pressed_face(delta)
    cd = patch_contact(mesh, x)
    f0, _, n0, _ = contact_force(cd, x)
    assert n0 == 0  # intact: no contact anywhere
    c = mesh.cohesive[e]
    length = np.linalg.norm(0.5 * (x[c[1]] + x[c[2]] - x[c[0]] - x[c[3]]))
    w = 0.5 * length
    # the element is still glued round its vertex fans: same glue group on both faces
    group = np.zeros(mesh.n_nodes, np.int64)
    alive = np.ones(mesh.n_cohesive, np.bool_)
    alive[e] = False
    C.glue_groups(mesh.cohesive, alive, group)
    assert group[c[0]] == group[c[3]] and group[c[1]] == group[c[2]]
    deleted = ~alive
    dissipated = np.zeros(mesh.n_cohesive)
    e_coh = 0.5 * K_N * w * 2 * delta**2  # compression energy at the two node pairs
    dissipated[e] = e_coh  # what the cohesive kernel books at deletion
    handed = wheel_contact.hand_over_compression(x, mesh.cohesive, deleted, cd.coh_alive,
                                                 dissipated, K_N, 1.0)
    assert handed == pytest.approx(e_coh, rel=1e-9) and dissipated[e] == pytest.approx(0.0)
    wheel_contact.refresh_surfaces(x, mesh.cohesive, deleted, cd, K_N, 1.0)
    f, pen, n, e_pen, d_hand = contact_force(cd, x, with_dissipation=True)
    assert n == 4 and pen == pytest.approx(delta, rel=1e-6)  # two node pairs, two passes
    # the top face's node pair (c[2], c[3]) gets the element's compression k_n w delta
    t = x[c[1]] - x[c[0]]
    normal = np.array([-t[1], t[0]]) / np.linalg.norm(t)
    for i in (c[2], c[3]):
        assert f[i] @ normal == pytest.approx(K_N * w * delta, rel=1e-6)
    assert abs(f.sum(0)).max() <= 1e-12 * np.abs(f).sum()
    # each pair carries that force at its full penalty, from a zero short of the overlap:
    # it stores f^2 / (2 k) and the rest of what the element held is booked as dissipated
    kfull = np.array([cd.k_seg[i] for i in c])
    f_pass = 0.5 * K_N * w * delta
    assert e_pen == pytest.approx(np.sum(f_pass**2 / (2 * kfull)), rel=1e-6)
    assert e_pen + d_hand == pytest.approx(e_coh, rel=1e-6)
    assert cd.fmeta[C.FMETA_OFFSET_WORK] == pytest.approx(d_hand, rel=1e-12)
    np.testing.assert_allclose(cd.pen_off[c], delta - f_pass / kfull, rtol=1e-6)
    assert np.all(cd.k_scale == 1.0)  # the element's softer share is gone after one call


def test_handed_over_pair_meets_its_full_penalty_under_more_compression():
    """After the hand-over, pressing the faces further by ``dd`` raises each pass's force by
    its full penalty times ``dd`` (the element's share, k_n w / 2, is about half of it on
    this mesh; on the 0.71 mm particle, 1/20: a pair kept at that share sank
    0.016 mm into a fragment under 26 N on the 0.71 mm particle)."""
    delta, dd = 1e-3, 5e-4
    mesh, x, e = patch_with_pressed_face(delta)
    cd = patch_contact(mesh, x)
    deleted = np.zeros(mesh.n_cohesive, np.bool_)
    deleted[e] = True
    wheel_contact.refresh_surfaces(x, mesh.cohesive, deleted, cd, K_N, 1.0)
    c = mesh.cohesive[e]
    top = mesh.cohesive_triangles[e, 1]
    t = x[c[1]] - x[c[0]]
    normal = np.array([-t[1], t[0]]) / np.linalg.norm(t)
    f0, *_ = contact_force(cd, x)
    x2 = x.copy()
    x2[mesh.triangles[top]] -= dd * normal
    f1, pen, n, _ = contact_force(cd, x2)
    assert n == 4 and pen == pytest.approx(delta + dd, rel=1e-6)
    # two passes: the node's own pair and its opposite node's pair on the node's face
    # (COH2D4 order, face 1-2 on face 4-3: c[1] faces c[2], c[0] faces c[3])
    for i, j in ((c[2], c[1]), (c[3], c[0])):
        assert (f1[i] - f0[i]) @ normal == pytest.approx((cd.k_seg[i] + cd.k_seg[j]) * dd,
                                                         rel=1e-6)
