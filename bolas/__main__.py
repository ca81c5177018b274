from bolas.cli import main

raise SystemExit(main())
