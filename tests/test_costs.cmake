# Included by ctest (TEST_INCLUDE_FILES of tests/, after the discovered gtest cases): the cases
# that take longest here get a COST, so that `ctest -j` starts them first in a fresh build
# folder too (later runs use the times ctest records). Seconds, release build, 2026-12-24;
# a name that no longer exists is ignored.
foreach(entry
    "InterruptsCli.RunWithFiguresInterruptedAtManyPointsHoldsOneCompleteSet 43"
    "ReproduceCli.SameSeedGivesTheSameBytesWhateverTheThreadCount 38"
    "InterruptsCli.ReproduceInterruptedAtManyPointsHoldsOneCompleteSet 27"
    "ProgressCli.ALongRunShowsProgressOnATerminalOnly 18"
    "MpiSweep.BadInputIsReportedOnceWithExitTwoAndNoOutput 15"
    "RunCli.EveryExampleWritesTheContractFiles 11"
    "MpiReproduce.RanksGiveTheBytesOfOneProcessAndRankZeroAloneReports 10"
    "OutputsCli.ReproduceRerunHoldsOnlyTheNewRunsFiles 9"
    "MpiSweep.RanksAndThreadsGiveTheBytesOfOneProcess 8"
    "ExportCli.HeaderArithmeticIsWhatTheToolEmulatesBitForBit 7"
    "NewCli.EveryTemplateChecksAndRunsAsItIs 7"
    "NoAllocation.SampledHomingStepLoopEveryAgentModel 7"
    "OutputsCli.ManyAgentsShareTheFigureBudget 7"
    "SweepCheckpointCli.ARunKilledWithASignalResumesToTheBytesOfAnUninterruptedRun 6")
  string(REPLACE " " ";" entry "${entry}")
  list(GET entry 0 name)
  list(GET entry 1 cost)
  set_tests_properties("${name}" PROPERTIES COST ${cost})
endforeach()
