import shutil
from pathlib import Path

import numpy as np
import pytest

from modules import Catalog
from modules.catalog import CONFIG_DIR

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def test_catalog(tmp_path_factory) -> Catalog:
    """The shipped catalog plus the generalized module of Fig. 3.2 (ID 950)."""
    d = tmp_path_factory.mktemp("catalog")
    for f in (CONFIG_DIR / "modules").glob("*.yaml"):
        shutil.copy(f, d)
    shutil.copy(DATA / "Fig32.yaml", d)
    return Catalog.load(d)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
