"""Recording of ``playback`` (placeholder replaced below)."""


def record(rec, *, outputs, inputs, params, **_):
    return None
