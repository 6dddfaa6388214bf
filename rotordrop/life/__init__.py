"""A backup bearing's life: a history of drops on one bearing pair, what wears and when it
crosses a limit (docs/life.md).

The room sits above ``campaign`` (each drop is a campaign of one; the forecast is a
prediction) and ``fitting`` (a drop the bearing's set does not explain is diagnosed), and
below the command line.
"""
