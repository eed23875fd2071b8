from granmd.cli import main

main()
