"""Post-processing: tables, figures, reproduction notes and the README status block.

- :mod:`.render`: one :class:`~.render.Table` written as CSV, Markdown, LaTeX booktabs and HTML.
- :mod:`.tables`: the builders of the study's result tables (and ours).
- :mod:`.setup_tables`: the tables of the experimental setup (action spaces,
  hyperparameters of every run).
- :mod:`.ablation`: the recipe ablation's rows, summary and table.
- :mod:`deepdispatch.style`: the one figure style (colour-blind-safe Okabe-Ito palette).
- :mod:`.figures`: every figure of the report, PNG at the configured dpi and PDF.
- :mod:`.notes`: the reproduction-notes page (deviations from the study).
- :mod:`.readme`: the README status block between ``<!-- status:start -->`` markers.

All numbers come from the pipeline's results; the study's published figures come from
``resources/study`` (see :func:`deepdispatch.evaluate.load_study`).
"""
