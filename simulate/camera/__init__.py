"""The synthetic high-speed camera: simulated impacts rendered as backlit recordings.

A renderer of recordings, not part of the force balance: it imports the simulator, never the
other way round. The entry points live in :mod:`simulate.camera.drops` and are re-exported
here::

    from simulate.camera import CameraSettings, DropScatter, render_drop, write_drop, render_batch
"""

from simulate.camera.drops import (
    TRUTH_COLUMNS,
    CameraSettings,
    DropScatter,
    RenderedDrop,
    condition_label,
    draw_scatter,
    render_batch,
    render_drop,
    sidecar_for,
    write_drop,
)

from simulate.camera.drops import __all__  # noqa: E402,F401  (one list of the public names)
