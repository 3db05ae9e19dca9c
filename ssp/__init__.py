"""The system structure ``FlexibleRobot.ssd`` and the scenarios ``scenarios/<id>.ssv``, as data."""
