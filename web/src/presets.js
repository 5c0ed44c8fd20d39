// Starting points of the submit form: the paper's silo (free, forced, a sweep
// over W/W_D) and small silos that run in minutes. Values are the silo
// shorthand of the scene format, SI units; W is in units of W_D = 2 pi Rs^3 rho_b.
const paperMaterial = {
  youngs_modulus: 7e7, poisson_ratio: 0.25, density: 2500, restitution: 0.95, friction: 0.5,
};

export const PRESETS = [
  {
    id: 'small-free', title: 'Small silo, free discharge (14 000 grains)', process: 'silo-discharge',
    scene: { name: 'small-free', seed: 1,
      silo: { silo_diameter: 0.02, orifice_diameter: 0.01, grain_diameter: 0.001, grain_count: 14000 },
      outputs: { fields: { every: 5000, bin_size: 0.001 } } },
  },
  {
    id: 'small-forced', title: 'Small silo, forced W = 20 W_D', process: 'silo-discharge',
    scene: { name: 'small-forced', seed: 1,
      silo: { silo_diameter: 0.02, orifice_diameter: 0.01, grain_diameter: 0.001, grain_count: 14000,
        overweight: 20 },
      outputs: { fields: { every: 5000, bin_size: 0.001 } } },
  },
  {
    id: 'small-sweep', title: 'Small silo, sweep W/W_D = 0, 4, 20, 35, 114', process: 'silo-sweep',
    overweights: [0, 4, 20, 35, 114],
    scene: { name: 'small-sweep', seed: 1,
      silo: { silo_diameter: 0.02, orifice_diameter: 0.01, grain_diameter: 0.001, grain_count: 14000 },
      outputs: { fields: { every: 5000, bin_size: 0.001 } } },
  },
  {
    id: 'paper-free', title: 'Paper: Ds = 30 mm, D = 15 mm, free discharge', process: 'silo-discharge',
    scene: { name: 'paper-free', seed: 1,
      silo: { silo_diameter: 0.03, orifice_diameter: 0.015, grain_diameter: 0.001, fill_height: 0.36,
        material: { ...paperMaterial } },
      outputs: { fields: { every: 5000, bin_size: 0.001 } }, numerics: { dt: 5e-6 } },
  },
  {
    id: 'paper-forced', title: 'Paper: forced W = 114 W_D', process: 'silo-discharge',
    scene: { name: 'paper-forced', seed: 1,
      silo: { silo_diameter: 0.03, orifice_diameter: 0.015, grain_diameter: 0.001, fill_height: 0.36,
        overweight: 114, material: { ...paperMaterial } },
      outputs: { fields: { every: 5000, bin_size: 0.001 } }, numerics: { dt: 5e-6 } },
  },
  {
    id: 'paper-sweep', title: 'Paper: sweep W/W_D = 0, 4, 20, 35, 114', process: 'silo-sweep',
    overweights: [0, 4, 20, 35, 114],
    scene: { name: 'paper-sweep', seed: 1,
      silo: { silo_diameter: 0.03, orifice_diameter: 0.015, grain_diameter: 0.001, fill_height: 0.36,
        material: { ...paperMaterial } },
      outputs: { fields: { every: 5000, bin_size: 0.001 } }, numerics: { dt: 5e-6 } },
  },
  {
    id: 'tiny', title: 'Tiny check run (200 grains)', process: 'silo-discharge',
    scene: { name: 'tiny', seed: 7,
      silo: { silo_diameter: 0.008, orifice_diameter: 0.004, grain_diameter: 0.001, grain_count: 200,
        settle_max_time: 0.5, discharge_max_time: 1.0, stall_time: 0.2 },
      outputs: { fields: { every: 2000, bin_size: 0.001 }, series_interval: 0.002 } },
  },
];
