"""The application layer: tracks -> kinematics -> fits -> e_n -> statistics, and the CLI.

The stages are folders, each importing only those below it: :mod:`restitution.drop` (one
drop: kinematics, fits, uncertainty, its figures), :mod:`restitution.batch` (many recordings
-> drops.csv), :mod:`restitution.condition` (statistics, measured vs simulated, the model
fit), :mod:`restitution.report` (report.html) and :mod:`restitution.commands` (the CLI).
:mod:`restitution.tables` describes every results table.

The names a notebook needs are importable from here; each loads its module on first use
(scikit-image's lazy loader), so ``import restitution`` stays cheap::

    import restitution as rs
    kin = rs.to_physical(track, meta, mm_per_px=0.02)
    fit = rs.fit_impact(kin)                      # fit.e_n, fit.e_n_err, fit.v_m_s, ...
    result = rs.process_recordings(["sample_videos"], "results")
    rs.write_stats("results"); rs.run_compare("results"); rs.write_report("results")

See docs/api.md.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "drop.kinematics": ["Kinematics", "ScaleCalibration", "calibrate_scale", "to_physical"],
        "drop.fit": ["FitSettings", "FlightFit", "ImpactFit", "fit_flight", "fit_impact"],
        "batch.runner": ["BatchResult", "ProcessSettings", "process_one", "process_recordings"],
        "batch.track_only": ["TrackOnlySettings", "track_recordings"],
        "condition.stats": ["read_drops", "summarise", "write_stats"],
        "condition.compare": ["CompareSettings", "compare_conditions", "read_run_tables"],
        "condition.compare_run": ["CompareOptions", "CompareRun", "run_compare"],
        "condition.model_fit": ["ModelFit", "fit_model", "rank_models"],
        "report.page": ["write_report"],
        "tables": ["Column", "Table"],
        "errors": ["RestitutionError"],
    },
)
