"""``minirotor gui``: the report's ground-station GUI (live sensors, calibration, gains, waypoints) in a browser.

It speaks to the vehicle only through :mod:`gcs_tools` (MAVLink), like any
ground station.  :mod:`.bridge` owns the connection, :mod:`.frames` turns
telemetry into what the page plots, :mod:`.forms` checks what the page sends,
:mod:`.security` decides who may drive it, :mod:`.server` is the ASGI app and
:mod:`.cli` the command.  The page (``static/``) ships with uPlot, no CDN.
See docs/gui.md.
"""
