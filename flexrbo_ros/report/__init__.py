"""The paper's numerical results from this project's model, as a report to share.

:func:`.build.write_report` computes the chosen sections, one module per part of the paper
(Fig. 4 :mod:`.nominal_response`, Fig. 5 :mod:`.karhunen_loeve`, Figs. 6-7
:mod:`.monte_carlo`, Table 2 :mod:`.table2`, Fig. 8 :mod:`.design_space`, Figs. 9-10 and
Table 4 :mod:`.optimisation`), puts the paper's printed values (:mod:`.paper_values`)
beside this model's, and writes ``report.md`` (figures as PNG files beside it) and
``report.html`` (one self-contained file: figures embedded, opens offline in any
browser). Each section adds its rows to the closing table of the differences from the
paper and their reasons.
"""
