"""Penalty contact with regularised Coulomb friction, as numba kernels over flat arrays.

The subpackage owns the contact of the model: the friction law of one node
(:mod:`~sandrepro.contact.friction`), the rigid wheel against nodes
(:mod:`~sandrepro.contact.wheel`), the contact surfaces and their classes
(:mod:`~sandrepro.contact.surfaces`), which faces are glued or exposed as cohesive elements
fail (:mod:`~sandrepro.contact.glue`), the candidate pairs of the node-to-segment contact
(:mod:`~sandrepro.contact.broad_phase`), its forces (:mod:`~sandrepro.contact.node_to_segment`)
and the one contact object holding every array they use, with its builder
(:mod:`~sandrepro.contact.setup`). Units: mm, N, MPa, t, s; energy mJ.
"""

from sandrepro.contact.broad_phase import (
    FMETA_CELL,
    FMETA_OFFSET_PARTICLE,
    FMETA_OFFSET_RAIL,
    FMETA_OFFSET_WORK,
    FMETA_OVERLAP_PARTICLE,
    FMETA_OVERLAP_RAIL,
    FMETA_PEN_PARTICLE,
    FMETA_PEN_RAIL,
    FMETA_RADIUS,
    FMETA_RELEASED,
    FMETA_SIZE,
    META_FRESH,
    META_N_ACTIVE_SEG,
    META_N_BUILDS,
    META_N_CELLS,
    META_N_PAIRS,
    META_N_SLAVES,
    META_N_TESTS,
    META_SIZE,
    build_pairs,
    build_pairs_grow,
    grow_pair_list,
    needs_rebuild,
    pair_allowed,
    pair_radius,
    point_segment_distance2,
    search_radius,
    within_distance,
)
from sandrepro.contact.friction import coulomb_return_map, release_stick
from sandrepro.contact.glue import (
    find_root,
    glue_groups,
    glue_partners,
    join_sets,
    tributary_lengths,
    update_segment_active,
)
from sandrepro.contact.node_to_segment import (
    segment_contact_forces,
    segment_contact_step,
)
from sandrepro.contact.setup import ContactData, contact_data
from sandrepro.contact.surfaces import (
    CLASS_PARTICLE,
    CLASS_RAIL,
    Segments,
    default_class_tables,
    owner_edge_segments,
    particle_segments,
    rail_segments,
)
from sandrepro.contact.wheel import wheel_contact_forces

__all__ = [
    "CLASS_PARTICLE", "CLASS_RAIL", "FMETA_CELL", "FMETA_OFFSET_PARTICLE",
    "FMETA_OFFSET_RAIL", "FMETA_OVERLAP_PARTICLE", "FMETA_OVERLAP_RAIL",
    "FMETA_OFFSET_WORK", "FMETA_PEN_PARTICLE", "FMETA_PEN_RAIL", "FMETA_RADIUS",
    "FMETA_RELEASED", "FMETA_SIZE",
    "META_FRESH", "META_N_ACTIVE_SEG",
    "META_N_BUILDS", "META_N_CELLS", "META_N_PAIRS", "META_N_SLAVES", "META_N_TESTS",
    "META_SIZE", "ContactData", "Segments", "build_pairs",
    "build_pairs_grow", "contact_data", "coulomb_return_map", "default_class_tables",
    "find_root", "glue_groups", "glue_partners", "grow_pair_list", "join_sets",
    "needs_rebuild", "owner_edge_segments", "pair_allowed", "pair_radius", "particle_segments",
    "point_segment_distance2",
    "rail_segments", "release_stick", "search_radius", "segment_contact_forces",
    "segment_contact_step", "tributary_lengths", "update_segment_active",
    "wheel_contact_forces", "within_distance",
]
