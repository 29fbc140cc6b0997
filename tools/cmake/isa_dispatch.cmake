# Runtime ISA dispatch for the kernels of a portable x86-64 build (src/kernels/isa.h).
#
# mmism_isa_dispatch_library(name DEPS lib... BASELINE file.cpp...): the library of the calling
# folder, whose .cpp files (but the BASELINE ones) are compiled once per level of
# MMISM_ISA_LEVELS into an object library; tools/cmake/isa_variant.sh turns each into one
# self-contained object whose only global symbols are its entry points with the suffix ".ISA",
# and tools/cmake/isa_stubs.sh writes the stubs that carry the plain names and jump to the
# variant chosen at load. The library holds the three objects, the stubs and the BASELINE files.
# tests/kernels/check_isa_variants.sh checks the objects.

# The levels, lowest first (the order of kern::Isa), and their flags: the features
# src/kernels/isa.cpp asks cpuid for. The baseline is plain x86-64 (SSE2), which every x86-64
# CPU runs; SSE4.1/4.2 add to Eigen's float packets only rounding and blend ops the kernels
# hardly use (docs/performance.md).
set(MMISM_ISA_LEVELS sse avx2 avx512)
set(MMISM_ISA_FLAGS_sse "")
set(MMISM_ISA_FLAGS_avx2 -mavx2 -mfma)
set(MMISM_ISA_FLAGS_avx512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx2 -mfma)

function(mmism_isa_dispatch_library name)
  cmake_parse_arguments(L "" "" "DEPS;BASELINE" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  list(TRANSFORM L_BASELINE PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
  list(REMOVE_ITEM srcs ${L_BASELINE})
  set(variant_script ${PROJECT_SOURCE_DIR}/tools/cmake/isa_variant.sh)
  set(stubs_script ${PROJECT_SOURCE_DIR}/tools/cmake/isa_stubs.sh)
  set(objects)
  set(stub_args)
  set(stub_deps)
  foreach(isa ${MMISM_ISA_LEVELS})
    set(part ${name}_${isa})
    add_library(${part} OBJECT ${srcs})
    target_compile_options(${part} PRIVATE ${MMISM_ISA_FLAGS_${isa}})
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # Function-local statics of inline code (Eigen's cache sizes) would be STB_GNU_UNIQUE,
      # which objcopy cannot make local: plain weak symbols instead.
      target_compile_options(${part} PRIVATE -fno-gnu-unique)
    endif()
    target_include_directories(${part} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
    target_compile_definitions(${part} PRIVATE ${MMISM_CORE_DEFS})
    target_link_libraries(${part} PRIVATE ${L_DEPS} OpenMP::OpenMP_CXX Eigen3::Eigen
      nlohmann_json::nlohmann_json)
    set(obj ${CMAKE_CURRENT_BINARY_DIR}/${part}.o)
    add_custom_command(OUTPUT ${obj} ${obj}.entries
      COMMAND sh ${variant_script} ${isa} ${obj} ${obj}.entries ${CMAKE_LINKER} ${CMAKE_NM}
        ${CMAKE_OBJCOPY} ${CMAKE_READELF} $<TARGET_OBJECTS:${part}>
      DEPENDS ${part} $<TARGET_OBJECTS:${part}> ${variant_script}
      COMMAND_EXPAND_LISTS VERBATIM
      COMMENT "Isolating the ${isa} variant of ${name}")
    list(APPEND objects ${obj})
    list(APPEND stub_args ${isa}:${obj}.entries)
    list(APPEND stub_deps ${obj}.entries)
  endforeach()
  set(stubs ${CMAKE_CURRENT_BINARY_DIR}/${name}_isa_stubs.cpp)
  add_custom_command(OUTPUT ${stubs}
    COMMAND sh ${stubs_script} ${stubs} ${stub_args}
    DEPENDS ${stub_deps} ${stubs_script} VERBATIM
    COMMENT "Writing the ISA dispatch stubs of ${name}")
  set_source_files_properties(${objects} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
  add_library(${name} STATIC ${L_BASELINE} ${stubs} ${objects})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_compile_definitions(${name} PRIVATE ${MMISM_CORE_DEFS} MMISM_ISA_DISPATCH)
  target_link_libraries(${name} PUBLIC ${L_DEPS} OpenMP::OpenMP_CXX
    PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen> $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
  # For tests/kernels/check_isa_variants.sh.
  set_target_properties(${name} PROPERTIES MMISM_ISA_OBJECTS "${objects}")
endfunction()
