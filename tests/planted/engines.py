"""Whether this machine can run engine "arkode" (the engine tests skip it where not)."""


def have_arkode() -> bool:
    """gcc and libsundials-dev present: engine "arkode" builds for a built-in model."""
    from flexflock_ref.engines.arkode import ArkodeEngine
    from flexflock_ref.engines.base import EngineUnavailable
    from flexflock_ref.models import model_of
    engine, model = ArkodeEngine(), model_of("quadratic", "asp", "quadratic")
    if not engine.available(model)[0]:
        return False
    try:
        engine.prepare(model)  # the probe builds nothing: the tests need the library to build too
    except EngineUnavailable:
        return False
    return True
