from tartarus_py.cli import main

raise SystemExit(main())
