# core/: the algorithm library. Knows no gRPC, protobuf or SQLite. One target per module.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ml ximgproc)
find_package(GDAL CONFIG REQUIRED)

# Modules in dependency order.
set(DIGMAP_CORE_MODULES common grid objects render export io sim ground segment classify surface pipeline fuse plan reloc sitemap CACHE INTERNAL "core modules")
# DIGMAP_SKIP_MODULES: modules to leave out of this build tree (development aid).
set(DIGMAP_SKIP_MODULES "" CACHE STRING "core modules to leave out (development aid)")
foreach(module ${DIGMAP_CORE_MODULES})
  if(module IN_LIST DIGMAP_SKIP_MODULES)
    continue()
  endif()
  # A module may already have been added by a dependent one (NOT TARGET guard).
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt AND NOT TARGET digmap_${module})
    add_subdirectory(${module})
  endif()
endforeach()
