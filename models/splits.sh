# The structure-level split of the real anatomy masks (listed with sources and licences in
# models/README.md, "Training data") used by models/train_default.sh (training) and
# bench/held_out_pairs.sh (evaluation): a structure is in exactly one list.
TRAIN_REAL=(frog_liver frog_stomach frog_heart frog_lung frog_skeleton frog_blood_vessels frog_eye_retina
  lateral_ventricle_left_allen fornix_allen anterior_commissure_allen cerebellar_hemisphere_left_allen
  caudate_left_bigbrain substantia_nigra_left_bigbrain brain_macaque_inia19)
HELD_OUT_REAL=(frog_kidney frog_nerve corpus_callosum_allen thalamus_left_bigbrain femur_distal_cgal_mesh
  precentral_gyrus_left_allen)
# The training flags of the shipped model (chosen by validation; see models/README.md).
TRAIN_FLAGS=(--lambda 0.0001 --laplacian-floor 0.3 --laplacian-first-stage-only)
