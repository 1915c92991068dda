# bdrl_nn: float32 Eigen networks (batch-major), losses, Adam, SAC policy head, tensor files.
# Eigen3::Eigen is an imported target, so its headers come in with -isystem (no -Werror noise).
add_library(bdrl_nn gemm.cc grad_check.cc init.cc layers.cc loss.cc mlp.cc optim.cc serialize.cc
            tanh_gaussian.cc tensor.cc)
target_include_directories(bdrl_nn PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_nn PUBLIC Eigen3::Eigen PRIVATE bdrl_warnings)
# GCC 12 reports (maybe-)uninitialized values inside its own AVX-512 intrinsics
# (_mm512_undefined_*) when Eigen's kernels inline them (GCC PR 105593, fixed in GCC 13).
set(BDRL_GCC12 "$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>")
target_compile_options(bdrl_nn PUBLIC
  "$<${BDRL_GCC12}:-Wno-maybe-uninitialized;-Wno-uninitialized>")
