"""Reporting: files, figures, the reproduction report."""
