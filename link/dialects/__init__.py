"""minirotor's own MAVLink dialect (``minirotor.xml``, generated into ``minirotor.py`` by ``generate.py``)."""
