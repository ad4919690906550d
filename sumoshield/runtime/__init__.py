"""The runtime loop: observe → delay → shield → actuate → record."""
