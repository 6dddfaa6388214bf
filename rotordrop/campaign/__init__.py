"""Campaigns: one model calibrated on many drops, its consistency across them, and the
validation of its predictions (leave-one-out, V&V 20) where drops were made
(docs/campaigns.md).

The room sits above ``fitting`` (it fits many records at once with the single-record
evaluators) and ``prediction`` (a validation predicts each held-out drop), and below the
command line.
"""
