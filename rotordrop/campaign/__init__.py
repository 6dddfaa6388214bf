"""Campaigns: one model calibrated on many drops, and the severity it predicts where nobody
dropped the rotor, with validated bands (docs/campaigns.md).

The room sits above ``fitting`` (it fits many records at once with the single-record
evaluators) and below the command line.
"""
