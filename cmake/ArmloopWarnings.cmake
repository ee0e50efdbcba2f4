# One warning set for every armloop target: armloop_target_warnings(<target>)
function(armloop_target_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
    $<$<COMPILE_LANG_AND_ID:C,GNU,Clang>:-Wall -Wextra -Wpedantic>)
endfunction()

# armloop_export(<target>): alias armloop::<target> and add it to the install export set.
# Every library target goes through here so the alias, warnings and the
# install export set stay consistent.
function(armloop_export target)
  add_library(armloop::${target} ALIAS ${target})
  set_property(GLOBAL APPEND PROPERTY ARMLOOP_EXPORT_TARGETS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${target})
endfunction()
