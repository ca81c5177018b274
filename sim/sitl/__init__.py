"""The SITL runner: three flight-software instances, the plant, the device emulators over
the real drivers, and the ground station over the radio-link emulator, in lock-step.

``sim.sitl`` is the only part of ``sim`` that may import ``fsw`` and ``ground``
(DESIGN.md, composition roots).

``sim.sitl.config``      run configuration (pydantic), fault flags;
``sim.sitl.environment`` geomagnetic field and Sun in the scene frame *(assumed models)*;
``sim.sitl.rigid``       the latched plant: target + latched modules as one rigid body
                         with wheel momenta (compiled RK4);
``sim.sitl.plant``       the phase-switching plant and the per-module ``PlantView`` adapter;
``sim.sitl.flight``      flight modules: ``fsw.flight.build_module`` when it exists, else a
                         driver-exercising harness;
``sim.sitl.groundlink``  ground station, radio links, procedures;
``sim.sitl.runner``      the lock-step loop and its records;
``sim.sitl.outputs``     timeline, summary, plots, animation;
``sim.sitl.bench``       ``bolas bench sitl`` (ours and Basilisk side by side).
"""
