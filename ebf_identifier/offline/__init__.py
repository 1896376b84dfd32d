"""Offline tools: re-identification from a bag, ``identify`` on a user's own bag, reports
and their figures.

Layer 5: imports the graph runner and every layer below; never a study
(docs/architecture.md).
"""
