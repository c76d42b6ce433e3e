"""Physics: bearing geometry and contact constants, rotor FE model, rig presets, the Scenario, the simulator, the measurement chain and the independent reference model."""
