"""One module per `wetimpact` sub-command, loaded lazily by :mod:`restitution.cli`."""
