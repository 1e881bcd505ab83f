"""ISO 2631-1 comfort evaluation and ride-safety metrics, batch and streaming.

Pure numerical code (numpy/scipy): :mod:`~comfort_eval.weighting` (Annex A weightings, analog
and digital), :mod:`~comfort_eval.metrics` (a_w, MTVV, VDV, ... and a_w from a PSD),
:mod:`~comfort_eval.comfort` (Annex C), :mod:`~comfort_eval.safety` (tyre load, suspension
travel), :mod:`~comfort_eval.evaluator` (block-wise evaluation). ``docs/iso2631.md`` explains
the definitions, the digital filter and its accuracy.
"""
