from mavcore.cli.main import main

main()
