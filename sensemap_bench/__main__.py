"""``python -m sensemap_bench``: the same entry point as the ``sensemap-bench`` command."""
from sensemap_bench.app import main

if __name__ == "__main__":
    main()
