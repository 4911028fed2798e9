"""Reporting: one study model, one document builder and writer, one section per study.

The claims and their verdicts (:mod:`.study`), the one document builder (:mod:`.builder`, on the
document model of :mod:`.document`), the one writer (:mod:`.writer`) and the Jinja2 rendering to
HTML and Markdown (:mod:`.render`); figures (:mod:`.style`, :mod:`.figures`, :mod:`.sweeps`); one
section per study: the paper's reproduction (the claims in :mod:`.claims`, the report in
:mod:`.reproduction_report`, the pipeline in :mod:`.reproduce`, :mod:`.stages`, :mod:`.evidence`,
its file layout in :mod:`.layout`), robustness (:mod:`.robustness`, :mod:`.robustness_claims`) and
the switching-frequency study (:mod:`.switching`, :mod:`.switching_claims`); the comparison of runs
(:mod:`.compare`)."""
