"""The Aero 2 plant: MJCF builder, parameters, rotor, actuator, sensor and disturbance physics."""
