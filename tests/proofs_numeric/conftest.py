"""Results several test modules of proofs_numeric read, computed once per session (per worker under xdist).

The values are read-only: a test that wants to change one works on a copy."""
import pytest


@pytest.fixture(scope="session")
def quick_certificate_verdicts():
    """Every certificate of the quick profile, as a tuple of verdicts."""
    from proofs_numeric.core.profiles import PROFILES
    from proofs_numeric.proofs import certificates
    return tuple(certificates.certificate_verdicts(PROFILES["quick"]))
