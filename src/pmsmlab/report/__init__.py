"""Reporting: the paper's claims and their checks (:mod:`.claims`), figures, and the
reproduction report, built once as a document (:mod:`.document`, :mod:`.content`) and
rendered to HTML and Markdown by Jinja2 templates (:mod:`.render`); the pipeline that
measures it all is :mod:`.reproduce`, its stages :mod:`.stages` and :mod:`.evidence`, its
file layout :mod:`.layout`."""
