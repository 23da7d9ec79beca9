"""The test suite; ``tests.helpers`` holds what the tests share (fake data, small models, stores)."""
