"""Whether this machine can run engine "arkode" (the engine tests skip it where not)."""


def have_arkode() -> bool:
    """gcc and libsundials-dev present: engine "arkode" builds for a built-in model."""
    from flexflock_ref.engines.arkode import available
    from flexflock_ref.models import model_of
    return available(model_of("quadratic", "asp", "quadratic"))[0]
