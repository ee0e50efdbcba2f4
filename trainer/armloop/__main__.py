from armloop.cli import main

main()
