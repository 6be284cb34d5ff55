# hexapod_hormone: the one parameters file. Every node loads it with
#   --ros-args --params-file config/hexapod.yaml
# and the experiment runner reads the same "/**" section. Keys, ranges and meanings are defined
# (with descriptions) in hexapod_hormone/core/config.py; an unknown key or bad value is refused.
/**:
  ros__parameters:
    use_sim_time: true         # every node follows the simulator's /clock
    mechanism: iahm            # ahm | iahm | tripod
    timing: lockstep           # lockstep | realtime
    control_period: 0.1        # s (MODEL.md §1: 10 Hz)
    seed: 0
    gui: false                 # sim node: true opens the PyBullet window
    cpu_idle_poll: auto        # sim node, lock-step: keep idle CPUs polling while the run goes on (a PM QoS
                               # request, needs root): auto = on a haltpoll KVM guest | always | never
    cpg:
      self_weight: 1.4
      cross_weight: 0.18
      bias: 0.0
      pcpg_threshold: 0.85
      pcpg_initial_up: 19
      pcpg_initial_down: 88
      mapping: amosii          # amosii | teaching
    hormone:
      alpha: 0.219
      beta: 0.2185
      gamma: 0.0005
      decay_convention: clearance   # clearance | retention (literal Eq. 1)
      window: 50
      contact_signal: force         # force | binary
      contact_threshold: 2.0
      stimulus_reduction: mean      # mean | sum
      mi_gain: 0.17
      mi_offset: 0.02
      mi_min: 0.02
      mi_max: 0.19
    receptors:
      schedule: round_robin    # round_robin | staggered | always (iAHM only)
      slot_steps: 20
    tripod:
      frequency_input: 0.1
    sim:
      substeps: 24
      solver_iterations: 50
      servo_rate: 24.0         # 1/s: motors drive the joint at this rate x position error (PyBullet
                               # positionGain = rate x physics step: 0.1 at 1/240 s, its default)
      foot_friction: 1.5
      ground_friction: 1.0
      body_friction: 0.5       # trunk and leg segments (PyBullet's default); the belly bears weight after damage
      foot_stiffness: 30000.0  # N/m, soft rubber feet (0 = rigid contact)
      foot_damping: 300.0      # N s/m
      merge_fixed_links: true  # urdf/hexapod_merged.urdf (fixed links folded in) instead of hexapod.urdf
      settle_time: 1.0
      heading_jitter_deg: 0.0
      motor_noise_rad: 0.0
      contact_noise_n: 0.0
    damage:
      mode: lifted             # lifted | limp | locked (set at start, shared by sim and injector)
      schedule: ""             # timed damage, e.g. "90:R2,L3" (disable R2 and L3 at t = 90 s); set at
                               # start, shared by injector, sim and gland (lock-step holds that step)
