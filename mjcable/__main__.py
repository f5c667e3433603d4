from mjcable.cli import main

raise SystemExit(main())
