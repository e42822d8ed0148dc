"""snake_common.domains: a sweep's workers get distinct domains, its caller's first."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from snake_common.domains import DOMAIN_IDS, claim_domain_id, release_domain_id, worker_domains

from snake_common import domains


def test_a_worker_never_claims_the_callers_own_domain(monkeypatch):
    # The caller's ROS_DOMAIN_ID is in use but locked by nobody: point the claim's
    # first candidate at it, as a pid that lands there does (snake-experiment with
    # ROS_DOMAIN_ID set once put both workers' graphs in it).
    own = claim_domain_id()
    release_domain_id(own)  # free again, as a domain that only the environment names
    ids = list(DOMAIN_IDS)
    monkeypatch.setattr(domains.os, "getpid", lambda: ids.index(own))
    got = worker_domains(3, own)
    try:
        assert got[0] == own and len(set(got)) == 3
    finally:
        for d in got[1:]:
            release_domain_id(d)


@settings(max_examples=25, deadline=None)
@given(st.sets(st.sampled_from(list(DOMAIN_IDS)), max_size=20))
def test_a_claim_avoids_what_it_is_told_to(avoid):
    got = claim_domain_id(avoid=avoid)
    try:
        assert got not in avoid
    finally:
        release_domain_id(got)
