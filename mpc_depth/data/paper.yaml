# The published numbers of Yao, Yang, Zhang and Wang, "Optimization of the Energy Consumption of
# Depth Tracking Control Based on Model Predictive Control for Autonomous Underwater Vehicles",
# Sensors 2019, 19(1), 162 -- every value of Tables 1-7 that the text keeps, cited by table and row.
# Units: errors in m, energy in N^2, reduction in %, settling time in s. The OCR prints some
# thousands separators as '.' (114.460 N^2 in Table 6): they are thousands here (114460).
citation: "Yao F., Yang C., Zhang M., Wang Y. Sensors 2019, 19(1), 162. doi:10.3390/s19010162"

settings:                     # Tables 1-2 and section 4
  table_1:
    A: [[1.0, 0.1464], [0.0, 0.7670]]
    B: [0.0001, 0.0011]
    C: [1.0, 0.0]
    prediction_horizon: 80
  table_2:
    alpha: 0.01
    beta: 1.0e-4
    control_interval: 0.16666666666666666   # Tc = 1/6 s
    simulation_interval: 400.0              # Tsim
    u_min: -16.0
    u_max: 16.0
    noise_dbw: 28                           # "28 dBW, in millimeters"
  plant: "135.0727 z'' + (214.9528 - 41.8985 |z'|) z' = u   (eq. 27)"

# each table: the scenario it comes from, its columns (controllers), and rows metric -> values
tables:
  table_3:
    title: "Step trajectory (Figure 2)"
    scenario: step.yaml
    columns: [conventional, energy]
    rows:
      settling_time: [12.67, 12.83]
      mean_abs_error: [0.05600, 0.05622]         # "average of absolute tracking error 1": 0-400 s
      mean_abs_error_steady: [0.02020, 0.02001]  # "error 2": 20-200 s and 220-400 s
      energy: [69813, 46141]
      reduction_pct: [null, 33.91]
  table_4:
    title: "Sinusoidal trajectory (Figure 3)"
    scenario: sine.yaml
    columns: [conventional, energy]
    rows:                                        # errors over 100-400 s
      max_abs_error: [0.12526, 0.13748]
      mean_abs_error: [0.03264, 0.05479]
      energy: [113380, 88334]
      reduction_pct: [null, 22.09]
  table_5:
    title: "Triangular trajectory (Figure 4)"
    scenario: triangle.yaml
    columns: [conventional, energy]
    rows:
      max_abs_error: [0.12219, 0.14056]
      mean_abs_error: [0.03073, 0.05173]
      energy: [89207, 65113]
      reduction_pct: [null, 27.01]
  table_6:
    title: "Sinusoidal trajectory with model uncertainty (Figure 5a-c)"
    scenario: sine.yaml
    columns: [conventional, "energy x=0", "energy x=0.1", "energy x=0.3", "energy x=0.5"]
    uncertainty: [0.0, 0.0, 0.1, 0.3, 0.5]      # plant.uncertainty of each column
    rows:
      max_abs_error: [0.13379, 0.16651, 0.16639, 0.16602, 0.16532]
      mean_abs_error: [0.03227, 0.05501, 0.05502, 0.05506, 0.05510]
      energy: [114460, 88881, 88979, 89263, 89782]
      reduction_pct: [null, 22.35, 22.26, 22.01, 21.56]   # against the conventional column
  table_7:
    title: "Triangular trajectory with model uncertainty (Figure 5d-f)"
    scenario: triangle.yaml
    columns: [conventional, "energy x=0", "energy x=0.1", "energy x=0.3", "energy x=0.5"]
    uncertainty: [0.0, 0.0, 0.1, 0.3, 0.5]
    rows:
      max_abs_error: [0.13496, 0.15562, 0.15564, 0.15549, 0.15478]
      mean_abs_error: [0.02998, 0.05151, 0.05155, 0.05167, 0.05190]
      energy: [89612, 64614, 64762, 65204, 66120]
      reduction_pct: [null, 27.90, 27.73, 27.24, 26.22]
