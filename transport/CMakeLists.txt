# Cyclone DDS transport (issue 4): filled in by the transport work.
