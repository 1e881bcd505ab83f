"""``ridecomfort report``: the paper's figures and tables from one command.

``ridecomfort report --out DIR`` runs the suite's own computations once (the handlers and
library functions behind ``ridecomfort modes``, ``road fit``, ``optimize --sensitivity
--speed-sweep``, ``frf``, ``simulate`` and ``bag analyze``) and writes

* ``DIR/report.md``: a self-contained Markdown report linking the PNG figures in ``DIR``;
* ``DIR/report.html``: the same document with the figures embedded (one file to mail);
* ``DIR/report.json``: every number the report shows, with the commands that reproduce them;
* ``DIR/*.png``: the figures (matplotlib, Agg backend);
* ``DIR/vehicle_quarter_car.yaml``, ``DIR/vehicle_optimum.yaml``: the designs as vehicle files,
  so that ``ridecomfort simulate/frf --vehicle ...`` reproduces their rows.

Modules: :mod:`ridecomfort.commands.report` (the parser and handler; imports nothing heavy), :mod:`.compute`
(calls the suite, collects the numbers), :mod:`.figures` (matplotlib, imported on use) and
:mod:`.document` (Markdown and HTML from one list of blocks), beneath them :mod:`.designs` (the
designs compared, their labels and files) and :mod:`.formatting` (how a number is written);
two optional sections with their own hooks: :mod:`.drive_validation` (recorded drives against
the model) and :mod:`.beyond_linear` (the linear and the nonlinear model on a rough road).
"""
