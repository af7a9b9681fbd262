"""Every public re-export resolves to the object defined in its module, and ``__all__`` lists what exists."""

import importlib

import pytest

import sb3_colregs

PACKAGES = ["sb3_colregs.colregs", "sb3_colregs.world", "sb3_colregs.scenarios", "sb3_colregs.planning",
            "sb3_colregs.navigation", "sb3_colregs.envs", "sb3_colregs.nn", "sb3_colregs.tesac", "sb3_colregs.control",
            "sb3_colregs.evaluation", "sb3_colregs.training", "sb3_colregs.teams"]


@pytest.mark.parametrize("package", PACKAGES)
def test_exports_resolve(package):
    mod = importlib.import_module(package)
    assert len(set(mod.__all__)) == len(mod.__all__), f"{package}.__all__ lists a name twice"
    for name in mod.__all__:
        obj = getattr(mod, name)
        home = getattr(obj, "__module__", None)
        if home is not None and home.startswith("sb3_colregs."):
            # A re-export is the object of its home module, not a copy.
            assert getattr(importlib.import_module(home), getattr(obj, "__name__", name), obj) is obj
    with pytest.raises(AttributeError, match="no attribute"):
        mod.not_a_name  # noqa: B018


def test_top_level_exports():
    from sb3_colregs.nn.extractor import TEFeaturesExtractor
    from sb3_colregs.tesac.tesac import TESAC

    assert sb3_colregs.TESAC is TESAC and sb3_colregs.TEFeaturesExtractor is TEFeaturesExtractor
    assert sb3_colregs.__version__ == "0.1.0"
