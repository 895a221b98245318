from pyrad.cli import main

main()
