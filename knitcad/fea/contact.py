"""Yarn-yarn contact in the deck: the penalty and friction settings, the contact surfaces and pairs.

For every touching pair of courses (i, j): ``*SURFACE, TYPE=ELEMENT`` named
``C00_NEAR_C01`` (faces of course 00 near course 01, end caps excluded) and
its mirror ``C01_NEAR_C00``, and ``*CONTACT PAIR`` with the higher course as
slave (first surface) and the lower as master, under one
``*SURFACE INTERACTION`` (``*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR``
with slope K, and ``*FRICTION`` mu, lambda). See :mod:`knitcad.fea.deck` for
the settings that matter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import MeshError, ParameterError
from .faces import face_table
from .inp import fmt
from .meshes import SolidMesh

__all__ = ["ContactSettings", "contact_faces", "contact_lines", "resolve_pairs"]


@dataclass(frozen=True)
class ContactSettings:
    """Yarn-yarn contact: penalty normal behaviour and Coulomb friction.

    ``stiffness`` (MPa/mm) defaults to ``10 E / element_size``; ``stick_slope``
    (N/mm^3) to ``stiffness / 10``; ``margin`` (mm), how far from the other
    yarn an element face may lie and still be in the contact surface, to
    ``R + element_size`` (R estimated from the cap areas); ``reach`` (mm),
    when the deck writer is given the centrelines, how far a face centroid may
    lie from the other yarn's centreline instead (default 3.5 R).
    ``adjust``: write ``ADJUST=adjust`` on each ``*CONTACT PAIR`` (None: no
    adjustment).
    """

    friction: float = 0.2
    stiffness: float | None = None
    stick_slope: float | None = None
    margin: float | None = None
    reach: float | None = None
    adjust: float | None = None
    type: str = "SURFACE TO SURFACE"
    interaction_name: str = "YARN_CONTACT"

    def __post_init__(self) -> None:
        if not (self.friction >= 0 and math.isfinite(self.friction)):
            raise ParameterError(f"friction must be >= 0, got {self.friction!r}")
        for name in ("stiffness", "stick_slope", "margin", "reach"):
            v = getattr(self, name)
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ParameterError(f"{name} must be positive, got {v!r}")
        if self.adjust is not None and not (self.adjust >= 0):
            raise ParameterError(f"adjust must be >= 0, got {self.adjust!r}")
        if self.type not in ("SURFACE TO SURFACE", "NODE TO SURFACE"):
            raise ParameterError(f"contact type must be SURFACE TO SURFACE or NODE TO SURFACE, got {self.type!r}")

    def resolved(self, mesh: SolidMesh, youngs_modulus: float) -> ContactSettings:
        """These settings with every default filled in for ``mesh`` and a yarn of modulus ``youngs_modulus``.

        K = 10 E / h, lambda = K / 10, margin R + h, reach 3.5 R (h the element
        size, R the mean yarn radius of the courses).
        """
        h = mesh.element_size
        K = self.stiffness if self.stiffness is not None else 10.0 * youngs_modulus / h
        radius = float(np.mean([c.yarn_radius for c in mesh.courses]))
        return ContactSettings(
            friction=self.friction,
            stiffness=K,
            stick_slope=self.stick_slope if self.stick_slope is not None else K / 10.0,
            margin=self.margin if self.margin is not None else radius + h,
            reach=self.reach if self.reach is not None else 3.5 * radius,
            adjust=self.adjust,
            type=self.type,
            interaction_name=self.interaction_name,
        )


def contact_faces(
    mesh: SolidMesh,
    a: int,
    b: int,
    margin: float,
    target: np.ndarray | None = None,
    exclude: np.ndarray | None = None,
    exclude_any: np.ndarray | None = None,
) -> np.ndarray:
    """Boundary faces (local element, face id) of course a near course b.

    Near: the face centroid within ``margin`` of a surface node of b, or,
    with ``target`` (k, 3) samples of b's centreline, within ``margin`` of
    those. Cap faces, faces whose nodes all lie in ``exclude`` (the grips), and
    faces with any node in ``exclude_any`` (a periodic cell's face nodes), are left out.
    """
    from scipy.spatial import cKDTree

    ca, cb = mesh.courses[a], mesh.courses[b]
    corners_tab, all_tab = face_table(mesh.element_type)
    bf = ca.boundary_faces
    corners = ca.elements[bf[:, 0][:, None], corners_tab[bf[:, 1] - 1]]
    caps = np.union1d(ca.cap_nodes[0], ca.cap_nodes[1])
    keep = ~np.all(np.isin(corners, caps), axis=1)
    cent = mesh.nodes[corners].mean(axis=1)
    tree = cKDTree(target if target is not None else mesh.nodes[cb.surface_nodes])
    d, _ = tree.query(cent, distance_upper_bound=margin)
    keep &= np.isfinite(d)
    if exclude is not None and exclude.size:
        face_nodes = ca.elements[bf[:, 0][:, None], all_tab[bf[:, 1] - 1]]
        keep &= ~np.all(np.isin(face_nodes, exclude), axis=1)
    if exclude_any is not None and exclude_any.size:
        face_nodes = ca.elements[bf[:, 0][:, None], all_tab[bf[:, 1] - 1]]
        keep &= ~np.any(np.isin(face_nodes, exclude_any), axis=1)
    return bf[keep]


def contact_lines(
    mesh: SolidMesh,
    pairs: Sequence[tuple[int, int]],
    contact: ContactSettings,
    *,
    short_names: Sequence[str],
    first_id: Sequence[int],
    centrelines: Sequence[np.ndarray] | None = None,
    exclude: np.ndarray | None = None,
    exclude_any: np.ndarray | None = None,
) -> tuple[list[str], dict[str, int]]:
    """The contact surfaces of every pair, the interaction and the ``*CONTACT PAIR`` cards.

    Parameters
    ----------
    mesh : TetMesh or HexMesh
    pairs : sequence of (int, int)
        Course pairs ``(i, j)``, ``i < j``.
    contact : ContactSettings
        Resolved (:meth:`ContactSettings.resolved`).
    short_names : sequence of str
        The courses' labels in surface names (``C00``...).
    first_id : sequence of int
        The id of each course's first element.
    centrelines : sequence of (k, 3) float, optional
        Samples of each course's centreline: a face is near the other course
        within ``contact.reach`` of its centreline (else within
        ``contact.margin`` of its surface nodes).
    exclude, exclude_any : (p,) int, optional
        Faces whose nodes all lie in ``exclude`` (grips) or any in ``exclude_any`` (cut faces) are left out.

    Returns
    -------
    lines : list of str
    surface_faces : dict of str to int
        The number of faces of each surface.

    Raises
    ------
    MeshError
        A surface came out empty: the two courses do not touch.
    """
    assert contact.stiffness is not None and contact.stick_slope is not None
    assert contact.margin is not None and contact.reach is not None
    lines: list[str] = []
    surface_faces: dict[str, int] = {}
    pair_names: list[tuple[str, str]] = []
    for i, j in pairs:
        names = []
        for a, b in ((i, j), (j, i)):
            target = np.asarray(centrelines[b]) if centrelines is not None else None
            dist = contact.reach if target is not None else contact.margin
            faces = contact_faces(mesh, a, b, dist, target, exclude, exclude_any)
            sname = f"{short_names[a]}_NEAR_{short_names[b]}"
            if faces.size == 0:
                raise MeshError(
                    f"deck: no face of {mesh.courses[a].name} lies within {dist:g} of "
                    f"{mesh.courses[b].name}: they do not touch (contact pair {i}, {j})"
                )
            surface_faces[sname] = int(faces.shape[0])
            lines.append(f"*SURFACE, NAME={sname}, TYPE=ELEMENT")
            lines.extend(f"{first_id[a] + int(el)}, S{int(fid)}" for el, fid in faces)
            names.append(sname)
        pair_names.append((names[1], names[0]))  # slave = higher course j, master = i
    if pairs:
        lines += [
            f"*SURFACE INTERACTION, NAME={contact.interaction_name}",
            "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
            fmt(contact.stiffness),
        ]
        if contact.friction > 0:
            lines += ["*FRICTION", f"{fmt(contact.friction)}, {fmt(contact.stick_slope)}"]
        opt = f", ADJUST={fmt(contact.adjust)}" if contact.adjust is not None else ""
        for slave, master in pair_names:
            lines += [
                f"*CONTACT PAIR, INTERACTION={contact.interaction_name}, TYPE={contact.type}{opt}",
                f"{slave}, {master}",
            ]
    return lines, surface_faces


def resolve_pairs(mesh: SolidMesh, contact_pairs: Sequence[tuple[int | str, int | str]]) -> list[tuple[int, int]]:
    """Course pairs given by index or name as sorted, distinct index pairs ``(i, j)``, ``i < j``.

    Raises
    ------
    ParameterError
        A course is not in the mesh, or a pair names one course twice.
    """
    pairs: list[tuple[int, int]] = []
    for p in contact_pairs:
        i, j = (mesh.course_index(k) for k in p)
        if i == j:
            raise ParameterError(f"a contact pair needs two different courses, got {p!r}")
        pair = (min(i, j), max(i, j))
        if pair not in pairs:
            pairs.append(pair)
    return pairs
