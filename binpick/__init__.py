"""binpick: visual and inertial bin-picking as Zenoh microservices."""
