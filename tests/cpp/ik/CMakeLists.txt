# armloop::ik suites: kinematics (DH vs axis form, analytic vs numeric
# Jacobian, the shared FK vectors the trainer writes), the solver, and the
# no-allocation proof (a checked build of the ik sources, like core's).
armloop_add_gtest(test_ik_kinematics
  SOURCES test_kinematics.cpp test_fk_vectors.cpp
  LIBS armloop::ik)
target_compile_definitions(test_ik_kinematics PRIVATE
  ARMLOOP_IK_FK_VECTORS="${PROJECT_SOURCE_DIR}/tests/data/ik/tsai7_fk_vectors.csv")
armloop_add_gtest(test_ik_solver
  SOURCES test_solver.cpp
  LIBS armloop::ik)

get_target_property(_ik_sources ik SOURCES)
get_target_property(_ik_dir ik SOURCE_DIR)
list(TRANSFORM _ik_sources PREPEND "${_ik_dir}/")
add_library(ik_eigen_no_malloc STATIC ${_ik_sources})
target_include_directories(ik_eigen_no_malloc PUBLIC "${_ik_dir}/include" PRIVATE "${ARMLOOP_IK_SEED_CONFIG_DIR}")
target_link_libraries(ik_eigen_no_malloc PUBLIC armloop::core PRIVATE armloop::models)
target_compile_definitions(ik_eigen_no_malloc PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(ik_eigen_no_malloc PUBLIC -UNDEBUG)
armloop_target_warnings(ik_eigen_no_malloc)
armloop_add_gtest(test_ik_no_alloc
  SOURCES test_no_alloc.cpp
  LIBS ik_eigen_no_malloc armloop_malloc_guard)
