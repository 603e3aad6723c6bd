# Which core sources need PCL: whole modules (every .cpp of cpp/src/<module>/) and single files named
# *_pcl.cpp in any module. HOLOSCENE_WITH_PCL=OFF leaves them out of the core and their headers out of the
# install; a new PCL module only needs its name added to HOLOSCENE_PCL_MODULES.
#   in:  HOLOSCENE_SOURCES (every core .cpp), HOLOSCENE_WITH_PCL
#   out: HOLOSCENE_PCL_MODULES, HOLOSCENE_PCL_SOURCES, HOLOSCENE_COMPONENTS (modules built, for
#        holoscene-config.cmake and the build summary)
set(HOLOSCENE_PCL_MODULES cloud)

set(HOLOSCENE_PCL_SOURCES)
foreach(_src ${HOLOSCENE_SOURCES})
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/cpp/src ${_src})
  string(REGEX REPLACE "/.*" "" _mod "${_rel}")
  if(_mod IN_LIST HOLOSCENE_PCL_MODULES OR _src MATCHES "_pcl\\.cpp$")
    list(APPEND HOLOSCENE_PCL_SOURCES ${_src})
  endif()
endforeach()

# Components = module folders of cpp/src; a PCL module only when PCL is in.
set(HOLOSCENE_COMPONENTS)
foreach(_src ${HOLOSCENE_SOURCES})
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR}/cpp/src ${_src})
  string(REGEX REPLACE "/.*" "" _mod "${_rel}")
  if(_mod IN_LIST HOLOSCENE_PCL_MODULES AND NOT HOLOSCENE_WITH_PCL)
    continue()
  endif()
  list(APPEND HOLOSCENE_COMPONENTS ${_mod})
endforeach()
if(HOLOSCENE_WITH_PCL)
  list(APPEND HOLOSCENE_COMPONENTS pcl)
endif()
list(REMOVE_DUPLICATES HOLOSCENE_COMPONENTS)
list(SORT HOLOSCENE_COMPONENTS)
message(STATUS "holoscene components: ${HOLOSCENE_COMPONENTS} (HOLOSCENE_WITH_PCL=${HOLOSCENE_WITH_PCL})")
