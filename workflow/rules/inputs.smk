# rules: inputs stage - public data -> network, demand, prices -> instances.
# Library: src/deepdispatch/inputs/. Scripts get everything through params: (never the
# global config), so a rule reruns only when its own inputs or params change: a tariff
# edit replans build_prices and the instances, not the demand rules.


include: "helpers/inputs.smk"


INPUT_FIGURES = expand(
    "results/figures/{name}.{ext}",
    name=["network_map", "demand_by_route", "electricity_price"],
    ext=["png", "pdf"],
)


rule inputs:
    input:
        expand("results/instances/{case}.json", case=CASE_IDS),
        INPUT_FIGURES,


rule retrieve_lodes:
    output:
        DOWNLOADS / "ca_od_main_JT00_2019.csv.gz",
    log:
        "results/logs/retrieve_lodes/retrieve_lodes.log",
    params:
        url=SOURCES["lodes2019"]["url"],
    threads: 1
    resources:
        mem_mb=500,
        runtime=30,
    retries: 1
    conda:
        "../envs/deepdispatch.yaml"
    shell:
        "python -c 'import sys; from deepdispatch.inputs.common import download; "
        "download(sys.argv[1], sys.argv[2], 60)' {params.url} {output} > {log} 2>&1"


rule retrieve_nhts:
    output:
        DOWNLOADS / "nhts2017_csv.zip",
    log:
        "results/logs/retrieve_nhts/retrieve_nhts.log",
    params:
        url=SOURCES["nhts2017"]["url"],
    threads: 1
    resources:
        mem_mb=500,
        runtime=30,
    retries: 1
    conda:
        "../envs/deepdispatch.yaml"
    shell:
        "python -c 'import sys; from deepdispatch.inputs.common import download; "
        "download(sys.argv[1], sys.argv[2], 60)' {params.url} {output} > {log} 2>&1"


# The network's own inputs, for each network (NETWORKS: the study's, and the scale grid's of
# under results/inputs/scale/): vertiports and routes, county flows (pairs beyond
# the published table modelled by the gravity model), mode-choice shares, demand. The
# departure curves and the prices are the same for both.
for _net, (_dir, _vertiports) in NETWORKS.items():
    _sfx = "" if _net == "study" else f"_{_net}"

    rule:
        name:
            f"build_network{_sfx}"
        output:
            vertiports=f"{_dir}/network/vertiports.csv",
            routes=f"{_dir}/network/routes.csv",
        log:
            f"results/logs/build_network{_sfx}/build_network{_sfx}.log",
        benchmark:
            f"results/benchmarks/build_network{_sfx}/build_network{_sfx}.tsv"
        params:
            vertiports=_vertiports,
            range_miles=config["aircraft"]["range_miles"],
            code=code_param(SCRIPTS / "inputs_network.py"),
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/inputs_network.py"

    rule:
        name:
            f"build_flows{_sfx}"
        input:
            unpack(_flows_inputs),
            vertiports=f"{_dir}/network/vertiports.csv",
        output:
            f"{_dir}/flows/county_flows.csv",
            provenance=f"{_dir}/flows/provenance.json",
            gravity=f"{_dir}/flows/gravity.json",
        log:
            f"results/logs/build_flows{_sfx}/build_flows{_sfx}.log",
        benchmark:
            f"results/benchmarks/build_flows{_sfx}/build_flows{_sfx}.tsv"
        params:
            source=config["demand"]["flows"]["source"],
            lodes_url=SOURCES["lodes2019"]["url"],
            download_dest=str(DOWNLOADS / "ca_od_main_JT00_2019.csv.gz"),
            timeout_s=config["data"]["download_timeout_s"],
            code=code_param(SCRIPTS / "inputs_flows.py"),
        threads: 1
        resources:
            mem_mb=2000,
            runtime=15,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/inputs_flows.py"

    rule:
        name:
            f"build_modechoice{_sfx}"
        input:
            vertiports=f"{_dir}/network/vertiports.csv",
            routes=f"{_dir}/network/routes.csv",
            context=RESOURCES / "county_context.csv",
            acs_income=RESOURCES / "county_income_acs_2014_2018.csv",
        output:
            coefficients=f"{_dir}/modechoice/coefficients.csv",
            values_of_time=f"{_dir}/modechoice/values_of_time.csv",
            shares=f"{_dir}/modechoice/shares.csv",
            incomes=f"{_dir}/modechoice/incomes.json",
        log:
            f"results/logs/build_modechoice{_sfx}/build_modechoice{_sfx}.log",
        benchmark:
            f"results/benchmarks/build_modechoice{_sfx}/build_modechoice{_sfx}.tsv"
        params:
            modechoice=config["demand"]["modechoice"],
            fare_per_mile=config["economics"]["fare_per_passenger_mile"],
            cruise_mph=config["aircraft"]["cruise_mph"],
            code=code_param(SCRIPTS / "inputs_modechoice.py"),
        threads: 1
        resources:
            mem_mb=1000,
            runtime=5,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/inputs_modechoice.py"

    rule:
        name:
            f"build_demand{_sfx}"
        input:
            vertiports=f"{_dir}/network/vertiports.csv",
            flows=f"{_dir}/flows/county_flows.csv",
            shares=f"{_dir}/modechoice/shares.csv",
            curves="results/inputs/demand/departure_curves.csv",
        output:
            daily=f"{_dir}/demand/daily_demand.csv",
            by_step=f"{_dir}/demand/demand_by_step.csv",
        log:
            f"results/logs/build_demand{_sfx}/build_demand{_sfx}.log",
        benchmark:
            f"results/benchmarks/build_demand{_sfx}/build_demand{_sfx}.tsv"
        params:
            code=code_param(SCRIPTS / "inputs_demand.py"),
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/inputs_demand.py"


rule build_departures:
    input:
        unpack(_departures_inputs),
    output:
        "results/inputs/demand/departure_curves.csv",
        provenance="results/inputs/demand/departures_provenance.json",
    log:
        "results/logs/build_departures/build_departures.log",
    benchmark:
        "results/benchmarks/build_departures/build_departures.tsv"
    params:
        source=config["demand"]["departures"]["source"],
        states=config["demand"]["departures"]["nhts_states"],
        cbsas=config["demand"]["departures"]["nhts_cbsas"],
        return_shift_hours=config["demand"]["departures"]["return_shift_hours"],
        nhts_url=SOURCES["nhts2017"]["url"],
        download_dest=str(DOWNLOADS / "nhts2017_csv.zip"),
        timeout_s=config["data"]["download_timeout_s"],
        code=code_param(SCRIPTS / "inputs_departures.py"),
    threads: 1
    resources:
        mem_mb=4000,
        runtime=15,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_departures.py"




rule build_prices:
    output:
        "results/inputs/prices/price_by_step.csv",
    log:
        "results/logs/build_prices/build_prices.log",
    benchmark:
        "results/benchmarks/build_prices/build_prices.tsv"
    params:
        date=config["prices"]["date"],
        suppliers=config["prices"]["suppliers"],
        code=code_param(SCRIPTS / "inputs_prices.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_prices.py"


# A case's instance from its network's inputs (a DAY case: the scale network's).
rule build_instance:
    input:
        unpack(_regime_inputs),
        unpack(_network_inputs),
        prices="results/inputs/prices/price_by_step.csv",
    output:
        "results/instances/{case}.json",
    log:
        "results/logs/build_instance/{case}.log",
    benchmark:
        "results/benchmarks/build_instance/{case}.tsv"
    params:
        case=_case_params,
        aircraft=config["aircraft"],
        economics=config["economics"],
        min_daily_demand=config["network"]["min_daily_demand"],
        code=code_param(SCRIPTS / "inputs_instance.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_instance.py"


rule plot_network_map:
    input:
        vertiports="results/inputs/network/vertiports.csv",
        routes="results/inputs/network/routes.csv",
        daily="results/inputs/demand/daily_demand.csv",
    output:
        png="results/figures/network_map.png",
        pdf="results/figures/network_map.pdf",
    log:
        "results/logs/plot_network_map/plot_network_map.log",
    benchmark:
        "results/benchmarks/plot_network_map/plot_network_map.tsv"
    params:
        min_daily_demand=config["network"]["min_daily_demand"],
        code=code_param(SCRIPTS / "inputs_figures.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_figures.py"


rule plot_demand_by_route:
    input:
        vertiports="results/inputs/network/vertiports.csv",
        routes="results/inputs/network/routes.csv",
        by_step="results/inputs/demand/demand_by_step.csv",
    output:
        png="results/figures/demand_by_route.png",
        pdf="results/figures/demand_by_route.pdf",
    log:
        "results/logs/plot_demand_by_route/plot_demand_by_route.log",
    benchmark:
        "results/benchmarks/plot_demand_by_route/plot_demand_by_route.tsv"
    params:
        blocks=config["episode"]["blocks"],
        steps=config["episode"]["steps"],
        code=code_param(SCRIPTS / "inputs_figures.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_figures.py"


rule plot_electricity_price:
    input:
        prices="results/inputs/prices/price_by_step.csv",
    output:
        png="results/figures/electricity_price.png",
        pdf="results/figures/electricity_price.pdf",
    log:
        "results/logs/plot_electricity_price/plot_electricity_price.log",
    benchmark:
        "results/benchmarks/plot_electricity_price/plot_electricity_price.tsv"
    params:
        blocks=config["episode"]["blocks"],
        steps=config["episode"]["steps"],
        suppliers=list(config["prices"]["suppliers"]),
        code=code_param(SCRIPTS / "inputs_figures.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_figures.py"


# Provenance of each network's inputs (the scale network's under results/inputs/scale/):
# sources used, tariffs, deviations, and the extrapolations (modelled flows, rescaled incomes).
for _net, (_dir, _vertiports) in NETWORKS.items():
    _sfx = "" if _net == "study" else f"_{_net}"

    rule:
        name:
            f"inputs_metadata{_sfx}"
        input:
            provenance=[
                f"{_dir}/flows/provenance.json",
                "results/inputs/demand/departures_provenance.json",
            ],
            coefficients=f"{_dir}/modechoice/coefficients.csv",
            prices="results/inputs/prices/price_by_step.csv",
            gravity=f"{_dir}/flows/gravity.json",
            incomes=f"{_dir}/modechoice/incomes.json",
        output:
            f"{_dir}/metadata.json",
        log:
            f"results/logs/inputs_metadata{_sfx}/inputs_metadata{_sfx}.log",
        params:
            suppliers=config["prices"]["suppliers"],
            network=_net,
            code=code_param(SCRIPTS / "inputs_metadata.py"),
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/inputs_metadata.py"
