"""Predictions with 95 % bands (docs/predictions.md): a calibrated model's severity
indicators at a drop nobody has made, each band stated part by part.

By stage: ``plan`` (which simulations one prediction needs), ``run`` (them, in one
pool), ``assemble`` (the bands from their indicators), ``page`` and ``curves`` (the HTML
page); ``predict`` ties them together (``predict``, ``predict_many``).  Beside them:
``calibration_file`` (what a calibration propagates), ``bands`` (the band arithmetic),
``settings`` (``--set``), ``indicators`` (the flat indicator names), ``measured`` (the
calibration's drops, measured), ``dense_curve`` (the value between the predicted speeds).
"""
