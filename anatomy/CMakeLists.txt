# Anatomy from a CT volume and its registration to the acquired patient (issue 16 parts 1 and 3).
# VTK stays inside tp_ct_anatomy's .cc files, PCL inside tp_ct_registration's, Embree inside
# tp_patient_view's: the headers carry only Eigen and the standard library.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel CommonExecutionModel IOImage
  FiltersCore)
tp_library(NAME tp_ct_anatomy SRCS ct_volume.cc iso_surface.cc surface_mesh.cc DEPS tp_core)
target_link_libraries(tp_ct_anatomy PRIVATE VTK::CommonCore VTK::CommonDataModel
  VTK::CommonExecutionModel VTK::IOImage VTK::FiltersCore)
tp_test(NAME anatomy_tests SRCS anatomy_test.cc DEPS tp_ct_anatomy)

# The acquired patient as the rig sees it (Embree ray casting), for the registration's tests and
# benchmark.
tp_library(NAME tp_patient_view SRCS patient_view.cc DEPS tp_ct_anatomy embree)

# Registration of the CT to the acquired patient (PCL: FPFH, SampleConsensusPrerejective, ICP).
find_package(PCL 1.13 REQUIRED COMPONENTS common filters kdtree search features registration
  sample_consensus)
tp_library(NAME tp_ct_registration SRCS ct_registration.cc DEPS tp_calib)
find_package(OpenMP REQUIRED)  # omp_set_num_threads(1): see ct_registration.h
target_link_libraries(tp_ct_registration PRIVATE OpenMP::OpenMP_CXX pcl_common pcl_filters pcl_kdtree pcl_search
  pcl_features pcl_registration pcl_sample_consensus)
target_include_directories(tp_ct_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tp_ct_registration PRIVATE ${PCL_DEFINITIONS})
tp_test(NAME ct_registration_tests SRCS ct_registration_test.cc
  DEPS tp_ct_registration tp_patient_view tp_ct_anatomy)

# Layered tissue haptics from the CT (issue 16 part 4): the surgery tissue config and the layers'
# signed distance grids (haptic_ctrl/tissue_sdf.h); the evaluation tool drives the simulated WAM.
tp_library(NAME tp_ct_tissue SRCS tissue_model.cc DEPS tp_ct_anatomy tp_haptic_ctrl)
target_compile_definitions(tp_ct_tissue PRIVATE
  TP_ANATOMY_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")
tp_test(NAME anatomy_tissue_tests SRCS tissue_model_test.cc DEPS tp_ct_tissue)
tp_binary(NAME tp_tissue_haptics SRCS tissue_haptics_benchmark.cc DEPS tp_ct_tissue tp_sim)
target_compile_definitions(tp_tissue_haptics PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The remote patient (issue 16 part 2): the surgery_remote scene rendered, reconstructed by the
# acquisition node and measured against ground truth, the CT registered to the received points
# (~30 s on 2 cores; skips naming TP_DATASETS without the CT). Also the measurement tool of
# scripts/surgery_scene.sh (SurgeryRemote.DISABLED_MeasureRenderedDataset).
tp_test(NAME surgery_remote_tests SRCS surgery_remote_test.cc
  DEPS tp_ct_registration tp_ct_anatomy tp_acquisition tp_datasets)
