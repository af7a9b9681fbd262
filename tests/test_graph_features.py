"""Edge features of the graph observation against hand-computed geometry."""

import numpy as np
import pytest

from sb3_colregs.envs.graph_features import (
    EDGE_FEATURES,
    IDX,
    N_NODE_FEATURES,
    POS_SCALE,
    TCPA_CLIP,
    TCPA_SCALE,
    VEL_SCALE,
    edge_features,
)


def _node(x, y, vx, vy, psi, own=False):
    row = np.zeros(N_NODE_FEATURES)
    row[IDX["x"]], row[IDX["y"]] = x / POS_SCALE, y / POS_SCALE
    row[IDX["vx"]], row[IDX["vy"]] = vx / VEL_SCALE, vy / VEL_SCALE
    row[IDX["cos_psi"]], row[IDX["sin_psi"]] = np.cos(psi), np.sin(psi)
    row[IDX["speed"]] = np.hypot(vx, vy) / VEL_SCALE
    row[IDX["is_own"]] = float(own)
    row[IDX["is_target"]] = float(not own)
    return row


def _edge(**kw):
    out = np.zeros(len(EDGE_FEATURES))
    for k, v in kw.items():
        out[EDGE_FEATURES.index(k)] = v
    return out


def test_head_on_pair_by_hand():
    # OS at the origin heading north at 5 m/s; target 1 km dead ahead heading south at 5 m/s.
    nodes = np.stack([_node(0, 0, 5, 0, 0.0, own=True), _node(1000, 0, -5, 0, np.pi)])
    e = edge_features(nodes, np.ones(2))
    # Closing at 10 m/s over 1000 m: TCPA 100 s, DCPA 0; each sees the other dead ahead.
    expected = _edge(d=1.0, cos_beta=1.0, v_rel=1.0, cos_psi_rel=-1.0, tcpa=100.0 / TCPA_SCALE)
    np.testing.assert_allclose(e[0, 1], expected, atol=1e-12)
    np.testing.assert_allclose(e[1, 0], expected, atol=1e-12)


def test_crossing_from_starboard_by_hand():
    # Target 1 km on the starboard beam heading west (-90°) at 5 m/s; OS heading north at 5 m/s.
    nodes = np.stack([_node(0, 0, 5, 0, 0.0, own=True), _node(0, 1000, 0, -5, -np.pi / 2)])
    e = edge_features(nodes, np.ones(2))
    # p = (0, 1000), v = (-5, -5): p·v = -5000, |v|² = 50 -> TCPA 100 s; |p×v| = 5000 -> DCPA 5000/√50 m.
    dcpa = 5000 / np.sqrt(50)
    np.testing.assert_allclose(
        e[0, 1],
        _edge(d=1.0, sin_beta=1.0, v_rel=np.sqrt(50) / VEL_SCALE, sin_psi_rel=-1.0,
              dcpa=dcpa / POS_SCALE, tcpa=100.0 / TCPA_SCALE),
        atol=1e-12,
    )
    # From the target's bow (pointing west) the OS, due west of it, is dead ahead; ψ_rel = +90°.
    np.testing.assert_allclose(
        e[1, 0],
        _edge(d=1.0, cos_beta=1.0, v_rel=np.sqrt(50) / VEL_SCALE, sin_psi_rel=1.0,
              dcpa=dcpa / POS_SCALE, tcpa=100.0 / TCPA_SCALE),
        atol=1e-12,
    )


def test_zero_relative_velocity_and_tcpa_clip():
    # Same velocity: TCPA 0, DCPA = range. Very slow opening: TCPA clipped to -TCPA_CLIP.
    nodes = np.stack([_node(0, 0, 5, 0, 0.0, own=True), _node(300, 400, 5, 0, 0.0), _node(-3000, 0, -5.01, 0, 0.0)])
    e = edge_features(nodes, np.ones(3))
    np.testing.assert_allclose(e[0, 1, EDGE_FEATURES.index("dcpa")], 0.5)
    assert e[0, 1, EDGE_FEATURES.index("tcpa")] == 0.0
    assert e[0, 1, EDGE_FEATURES.index("v_rel")] == 0.0
    # Target astern moving away at 10.01 m/s relative: true TCPA = -3000/10.01 s (inside the clip).
    np.testing.assert_allclose(e[0, 2, EDGE_FEATURES.index("tcpa")], -3000 / 10.01 / TCPA_SCALE)
    far = np.stack([_node(0, 0, 5, 0, 0.0, own=True), _node(-30000, 0, 4.0, 0, 0.0)])
    # Opening at 1 m/s from 30 km astern: TCPA = -30000 s, clipped.
    np.testing.assert_allclose(edge_features(far, np.ones(2))[0, 1, -1], -TCPA_CLIP / TCPA_SCALE)


def test_padding_and_diagonal_are_zero_and_batching_matches():
    rng = np.random.default_rng(0)
    nodes = rng.normal(size=(4, 3, 6, N_NODE_FEATURES))
    mask = np.ones((4, 3, 6))
    mask[..., 4:] = 0.0
    e = edge_features(nodes, mask)
    assert e.shape == (4, 3, 6, 6, len(EDGE_FEATURES))
    assert np.all(e[..., 4:, :, :] == 0) and np.all(e[..., :, 4:, :] == 0)
    assert np.all(e[..., np.arange(6), np.arange(6), :] == 0)
    # Batched evaluation equals frame-by-frame evaluation.
    np.testing.assert_array_equal(e[2, 1], edge_features(nodes[2, 1], mask[2, 1]))


@pytest.mark.parametrize("theta", np.linspace(-np.pi, np.pi, 9, endpoint=False))
def test_bearing_is_relative_to_the_observer_heading(theta):
    # Observer heading theta; a target exactly 30° to its starboard must give β = 30°.
    psi = theta
    bearing = psi + np.deg2rad(30.0)
    nodes = np.stack([_node(0, 0, 0, 0, 0.0, own=True),
                      _node(0, 0, 0, 0, psi), _node(500 * np.cos(bearing), 500 * np.sin(bearing), 0, 0, 0.0)])
    e = edge_features(nodes, np.ones(3))
    np.testing.assert_allclose(e[1, 2, 1:3], [np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30))], atol=1e-12)
