import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "data"
MINI = ROOT / "tests" / "fixtures" / "mini"


def shared(sub: str) -> Path:
    """A folder of ../shared/data, or skip the test with the reason."""
    path = SHARED / sub
    if not path.is_dir():
        pytest.skip(f"{path} is absent: the shared real data is not beside this checkout")
    return path


@pytest.fixture
def mini(tmp_path) -> Path:
    """A writable copy of the two-floor mini venue."""
    dst = tmp_path / "venues" / "mini"
    shutil.copytree(MINI, dst)
    return dst


@pytest.fixture(scope="session")
def mini_build(tmp_path_factory):
    """One template build of the mini venue, shared by read-only tests."""
    from g2g_build import pipeline
    root = tmp_path_factory.mktemp("minibuild")
    venue_dir = root / "venues" / "mini"
    shutil.copytree(MINI, venue_dir)
    report = pipeline.build_venue(venue_dir, root / "build", render="template")
    return root / "build" / "mini", report
