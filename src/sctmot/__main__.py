from sctmot.cli import main

main()
