# Layered tissue haptics of the surgery probe (issue 16 part 4; anatomy/tissue_model.h,
# haptic_ctrl/tissue_contact.h). To be folded into the station's site file.
#
# The probe: a sphere of this radius centred on the WAM's tool point (0 = a needle tip).
probe_radius_m: 0.002
sample_period_s: 0.001   # the haptic loop's period

# Layers from the CT, outermost first; each is the iso-surface value = iso_hu of the volume (inside:
# value >= iso_hu), rendered as a spring-damper along its signed distance's gradient while the probe
# is inside it. Each inner layer's iso_hu must be above the outer one's.
#   skin: Table 2's low level (500 N/m, 2 N s/m, haptic_ctrl/config/contact.yaml): felt soft.
#   bone: 40 000 N/m (16 x Table 2's high level) with Table 2's medium damping (5 N s/m). The sampled
#     wall alone is stable while b + B > K T / 2 (Gillespie & Cutkosky 1996): with a grasping hand
#     (10 N s/m) and the skin's 2 N s/m, up to about 34 000 N/m; the passivity controller below
#     keeps 40 000 N/m (and more: tp_tissue_haptics measures it) stable.
layers:
  - {name: skin, iso_hu: -400, stiffness: 500.0, damping: 2.0}
  - {name: bone, iso_hu: 300, stiffness: 40000.0, damping: 5.0}

# Time-domain passivity observer / controller (Hannaford & Ryu 2002, reference energy: Ryu et al.
# 2005): max_damping bounds the controller's variable damper (N s/m; alpha T / m << 2 for the arm's
# ~1.5 kg at the tip), energy_credit the dissipation the observer may bank (J).
passivity:
  enabled: true
  max_damping: 200.0
  energy_credit: 0.0
