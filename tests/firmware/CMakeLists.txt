# The exported header on an emulated STM32F405 (examples/firmware under qemu-system-arm).
# Label `firmware`; every case skips, saying why, when the cross tools are missing.
find_program(DCOUPLING_ARM_GCC arm-none-eabi-gcc)
find_program(DCOUPLING_ARM_NM arm-none-eabi-nm)
find_program(DCOUPLING_ARM_SIZE arm-none-eabi-size)
find_program(DCOUPLING_QEMU_ARM qemu-system-arm)
find_program(DCOUPLING_MAKE_PROGRAM NAMES make gmake)
set(firmware_tools_found TRUE)
foreach(tool DCOUPLING_ARM_GCC DCOUPLING_ARM_NM DCOUPLING_ARM_SIZE DCOUPLING_QEMU_ARM DCOUPLING_MAKE_PROGRAM)
  if(NOT ${tool})
    set(firmware_tools_found FALSE)
  endif()
endforeach()
if(DCOUPLING_ARM_GCC)
  # gcc-arm-none-eabi without libnewlib-arm-none-eabi has no rdimon.specs (semihosting).
  execute_process(COMMAND ${DCOUPLING_ARM_GCC} -print-file-name=rdimon.specs OUTPUT_VARIABLE rdimon_specs
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT IS_ABSOLUTE "${rdimon_specs}")
    set(firmware_tools_found FALSE)
  endif()
endif()
if(firmware_tools_found)
  set(firmware_defs DCOUPLING_ARM_GCC="${DCOUPLING_ARM_GCC}" DCOUPLING_ARM_NM="${DCOUPLING_ARM_NM}"
      DCOUPLING_ARM_SIZE="${DCOUPLING_ARM_SIZE}" DCOUPLING_QEMU="${DCOUPLING_QEMU_ARM}"
      DCOUPLING_MAKE="${DCOUPLING_MAKE_PROGRAM}")
else()
  message(STATUS "firmware tests: cross tools not found, the `firmware` tests will skip")
  set(firmware_defs DCOUPLING_ARM_GCC="" DCOUPLING_ARM_NM="" DCOUPLING_ARM_SIZE="" DCOUPLING_QEMU=""
      DCOUPLING_MAKE="")
endif()

add_executable(dcoupling_firmware_tests test_firmware.cpp ../cli/cli_harness.cpp)
target_include_directories(dcoupling_firmware_tests PRIVATE ../cli ../support)
target_link_libraries(dcoupling_firmware_tests PRIVATE dcoupling::codegen GTest::gtest_main dcoupling_warnings)
target_compile_definitions(dcoupling_firmware_tests PRIVATE ${firmware_defs})
dcoupling_test_paths(dcoupling_firmware_tests PROGRAM "$<TARGET_FILE:dcoupling_cli>")
add_dependencies(dcoupling_firmware_tests dcoupling_cli)
gtest_discover_tests(dcoupling_firmware_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS firmware)
