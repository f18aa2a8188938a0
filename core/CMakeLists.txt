# core/: the algorithm library. Knows no gRPC, protobuf or SQLite. One target per module.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ml ximgproc)
find_package(GDAL CONFIG REQUIRED)

# Modules in dependency order.
set(DIGMAP_CORE_MODULES common grid objects render export io sim ground segment classify pipeline fuse plan reloc CACHE INTERNAL "core modules")
foreach(module ${DIGMAP_CORE_MODULES})
  # A module may already have been added by a dependent one (NOT TARGET guard).
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt AND NOT TARGET digmap_${module})
    add_subdirectory(${module})
  endif()
endforeach()
