# core/: the algorithm library. Knows no gRPC, protobuf or SQLite. One target per module.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ml ximgproc)
find_package(GDAL CONFIG REQUIRED)

# Modules in dependency order.
set(DIGMAP_CORE_MODULES common grid objects io sim ground segment classify fuse plan render reloc CACHE INTERNAL "core modules")
foreach(module ${DIGMAP_CORE_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
