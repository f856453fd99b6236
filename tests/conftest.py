"""Fixtures of the cross-package tests."""

import pytest

from mr_bringup.runner import claim_domain_id


@pytest.fixture
def domain(monkeypatch):
    """A ROS domain id no other mrs run on this machine holds, for the test's duration."""
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    domain_id, lock = claim_domain_id()
    yield domain_id
    lock.close()
