"""The extension's surface queries are written once, on a base class of both surfaces."""

from __future__ import annotations

import numpy as np

from rough_terrain_env import _core


def test_heightfield_and_terrain_share_the_surface_queries() -> None:
    hf = _core.midpoint_displacement(4, 2.3, 2.0, 0.05, 3)
    terrain = _core.Terrain.on_heightfield(hf)
    for cls in (_core.Heightfield, _core.Terrain):
        assert issubclass(cls, _core.Surface)
        for name in ("height", "gradient", "normal", "section", "wheel_contact"):
            # Inherited, not repeated.
            assert name not in vars(cls), (cls, name)
            assert getattr(cls, name) is getattr(_core.Surface, name)
    x = np.linspace(0.1, 1.9, 7)
    y = np.full_like(x, 0.7)
    # A terrain without obstacles is its heightfield.
    assert np.array_equal(hf.height(x, y), terrain.height(x, y))
    assert np.array_equal(hf.gradient(x, y), terrain.gradient(x, y))
    assert np.array_equal(hf.normal(x, y), terrain.normal(x, y))
    assert np.array_equal(
        hf.section((0.0, 0.7), (1.0, 0.0), 0.1, 1.9),
        terrain.section((0.0, 0.7), (1.0, 0.0), 0.1, 1.9),
    )
    contact = (1.0, 0.7, 0.05), (0.0, 1.0, 0.0), 0.061, 0.066
    assert hf.wheel_contact(*contact) == terrain.wheel_contact(*contact)
    # The derived surfaces keep their type.
    assert isinstance(hf.with_section_tolerance(1e-4), _core.Heightfield)
    assert isinstance(terrain.with_bump(0.5, 0.1, 0.05), _core.Terrain)
