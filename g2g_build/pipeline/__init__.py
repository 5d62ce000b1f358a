"""The commands that run the stages: the declared stages (``stages``) and the build that runs
them (``run``), what changed since the last build (``changes``), the Dask cluster
(``cluster``), the build folder's generations, published atomically (``generations``), the
HDF5 writer (``route_file``), ``watch``, ``check``, ``init`` (``scaffold``), the wording review
page (``review``) and ``copy`` to a kiosk (``deploy``). The top room below ``cli``.

Rooms it may import: base, disk, text, sources, routing, kiosk, slm.

Its entry points, as ``pipeline.build_venue``: ``build_venue``, ``venue_name`` and ``clean``
(from ``run``, loaded on first use: ``copy`` and ``status`` never load the build).
"""

__all__ = ["build_venue", "clean", "venue_name"]


def __getattr__(name):
    if name in __all__:
        from g2g_build.pipeline import run
        return getattr(run, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
