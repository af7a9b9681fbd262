"""Every public re-export resolves to the object defined in its module."""

import importlib

import pytest

import sb3_colregs


@pytest.mark.parametrize("package", ["sb3_colregs.envs", "sb3_colregs.world"])
def test_lazy_exports_resolve(package):
    mod = importlib.import_module(package)
    for name in mod.__all__:
        obj = getattr(mod, name)
        assert obj is getattr(importlib.import_module(mod._LAZY[name]), name)
    with pytest.raises(AttributeError, match="no attribute"):
        mod.not_a_name  # noqa: B018


def test_top_level_exports():
    from sb3_colregs.nn.extractor import TEFeaturesExtractor
    from sb3_colregs.tesac.tesac import TESAC

    assert sb3_colregs.TESAC is TESAC and sb3_colregs.TEFeaturesExtractor is TEFeaturesExtractor
    assert sb3_colregs.__version__ == "0.1.0"
