"""Stand-ins the tests run against instead of the MuJoCo environments (importable as ``fakes.*``)."""
