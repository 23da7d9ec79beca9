import pytest

from tests.helpers.maps import make_world, office_grid


@pytest.fixture
def office_world():
    return make_world(office_grid(), map_id="office")
