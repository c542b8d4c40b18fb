"""The harness: runs, evaluation, suites, executors, leaderboards, viewers, perf benchmarks, the CLI."""
